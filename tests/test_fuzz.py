"""A short coverage-guided run of every fuzz target (issue #12): `python -m twr.fuzz`
must find nothing (a finding exits non-zero and writes the input as crash-<target>-*)."""

import json
import subprocess
import sys

import pytest

from twr.cli.fuzz import TARGETS, seeds


@pytest.mark.parametrize("target", TARGETS)
def test_fuzz_target_finds_nothing_in_a_short_run(target, tmp_path):
    r = subprocess.run([sys.executable, "-m", "twr.fuzz", target, "--seconds", "2"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    report = json.loads(r.stdout.strip().splitlines()[-1])
    assert report["target"] == target and report["executions"] > 20
    assert not list(tmp_path.glob("crash-*"))


@pytest.mark.parametrize("target", TARGETS)
def test_fuzz_seeds_pass_their_own_checks(target):
    from twr.cli import fuzz

    for s in seeds(target):
        fuzz.FUNCS[target](s)


def test_fuzz_targets_catch_what_they_guard_against(monkeypatch):
    """The checks can fail: a decoder that returns an altered message is caught."""
    from twr import link
    from twr.cli import fuzz

    real = link.Decoder.feed

    def lying(self, data):
        return [m._replace(seq=(m.seq + 1) & 0xFFFF) for m in real(self, data)]

    monkeypatch.setattr(link.Decoder, "feed", lying)
    with pytest.raises(AssertionError):
        fuzz.t_sent(seeds("sent")[1])

