"""Commands that would present nothing, or something wrong, as a result refuse in one
line instead (#29): empty plots (item 16)."""

import pytest

from conftest import run_twr


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "run.mcap"
    res = run_twr("log", "sim:twip?fast=1", "--out", path, "--duration", "1", "--quiet")
    assert res.returncode == 0, res.stderr
    return path


def _one_line(res, *words):
    err = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(err) == 1, (res.returncode, err)
    assert all(w in err[0] for w in words), err
    return err[0]


def test_a_plot_window_outside_the_log_is_refused_with_what_the_log_holds(log, tmp_path):
    out = tmp_path / "p.png"
    line = _one_line(run_twr("plot", log, "--from", "5000", "--to", "6000", "--out", out),
                     "no sample from 5000 s to 6000 s", "the log holds 0.0 s to")
    assert not out.exists(), line
    assert run_twr("plot", log, "--from", "0.2", "--to", "0.6", "--out", out).returncode == 0


def test_a_text_field_is_refused_naming_the_fields_that_can_be_drawn(log, tmp_path):
    out = tmp_path / "p.png"
    _one_line(run_twr("plot", log, "hello.firmware", "--out", out),
              "hello.firmware holds no number", "numeric fields are", "serial")
    assert not out.exists()
