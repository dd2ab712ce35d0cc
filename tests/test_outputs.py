"""Outputs (issue #10, items 6-8): every output path is checked before any work, logs are
never overwritten without --force, report folders are replaced as a whole, and files get
the modes of an ordinary write."""

import json
import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest

from twr.cli import main


@pytest.fixture
def inputs(tmp_path):
    """Small files of every input kind (their contents never matter: the output check
    comes first)."""
    from mcap.writer import Writer

    d = tmp_path / "in"
    d.mkdir()
    csv = d / "imu.csv"
    csv.write_text("t,ax,ay,az,gx,gy,gz\n" + "".join(f"{i / 100},0,0,9.8,0,0,0\n" for i in range(200)))
    motor = d / "motor.csv"
    motor.write_text("t,duty,current,count\n" + "".join(f"{i / 100},0.5,0.2,{i * 10}\n" for i in range(200)))
    log = d / "run.mcap"
    with open(log, "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()
    cap = d / "cap.bin"
    from twr.link import encode

    cap.write_bytes(encode("encoders", {"left": 1, "right": 2}))
    cal = d / "cal.json"
    cal.write_text("{}")
    return {"csv": csv, "motor": motor, "mcap": log, "cap": cap, "cal": cal}


def _commands(i, out):
    """(argv, flag) of every command that writes, with its output under ``out``."""
    return [
        (["log", "sim:twip", "--out", out / "x.mcap"], "--out"),
        (["recover", i["mcap"], "--out", out / "x.mcap"], "--out"),
        (["export", i["mcap"], "--csv", out / "csv"], "--csv"),
        (["decode", i["cap"], "--csv", out / "csv"], "--csv"),
        (["demo", "--out", out / "demo.mcap"], "--out"),
        (["sim", "twip", "--no-port", "--fast", "--duration", "1", "--capture", out / "x.bin"], "--capture"),
        (["calibrate", "imu", i["csv"], "--out", out / "c.json"], "--out"),
        (["calibrate", "imu", i["csv"], "--out", i["csv"].parent / "ok.json", "--report", out / "r"], "--report"),
        (["calibrate", "apply", i["cal"], i["csv"], "--out", out / "o.csv"], "--out"),
        (["calibrate", "export", i["cal"], "--c-header", out / "x.h"], "--c-header"),
        (["calibrate", "live", "sim:twip?fast=1", "--out", out / "c.json"], "--out"),
        (["fuse", i["csv"], "--out", out / "a.csv"], "--out"),
        (["identify", "motor", i["motor"], "--out", out / "rep"], "--out"),
        (["identify", "run", "sim:motor-rig?fast=1", "--out", out / "rep"], "--out"),
    ]


@pytest.fixture
def readonly_dir(tmp_path):
    """A folder nobody may write in, root included (root ignores the mode bits, so the
    folder is made immutable)."""
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() == 0:
        if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", d]).returncode:
            pytest.skip("running as root without chattr: no folder is read-only to root here")
    else:
        d.chmod(0o555)
    yield d
    if os.geteuid() == 0:
        subprocess.run(["chattr", "-i", d])
    d.chmod(0o755)


def _fails_fast_with_one_line(argv, flag, capsys):
    rc = main([str(a) for a in argv])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert rc == 2, (argv, err)
    # before any work: the error is the only line, no stage was announced, nothing printed
    assert len(err) == 1 and flag in err[0], (argv, err)
    assert captured.out == "", (argv, captured.out)
    return err[0]


def test_every_output_in_a_missing_folder_fails_before_any_work(inputs, tmp_path, capsys):
    for argv, flag in _commands(inputs, tmp_path / "nope"):
        line = _fails_fast_with_one_line(argv, flag, capsys)
        assert "does not exist; create it first" in line, line


def test_every_output_in_a_read_only_folder_fails_before_any_work(inputs, readonly_dir, capsys):
    for argv, flag in _commands(inputs, readonly_dir):
        line = _fails_fast_with_one_line(argv, flag, capsys)
        assert "cannot write in" in line, line
    assert list(readonly_dir.iterdir()) == []


def test_a_log_is_never_overwritten_without_force(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    out.write_bytes(b"an earlier, precious log" * 1000)
    assert main(["log", "sim:twip?fast=1", "--out", str(out), "--duration", "0.5", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "exists (24,000 bytes)" in err and "add --force to replace it" in err
    assert out.read_bytes().startswith(b"an earlier")
    assert main(["log", "sim:twip?fast=1", "--out", str(out), "--duration", "0.5", "--quiet",
                 "--force"]) == 0
    assert out.read_bytes().startswith(b"\x89MCAP")


def test_a_report_folder_is_replaced_as_a_whole(tmp_path, capsys):
    from motor_sessions import record, write_csv

    rec, _ = record(1, "quick")
    csv = tmp_path / "rig.csv"
    write_csv(csv, rec)
    out = tmp_path / "report"
    out.mkdir()
    for name in ("params.json", "run.mcap", "run.json"):  # an earlier `identify run`
        (out / name).write_text("{}")
    # an existing folder is refused without --force, as every command that writes does
    assert main(["identify", "motor", str(csv), "--out", str(out)]) == 2
    assert "add --force to replace it" in capsys.readouterr().err
    assert (out / "run.mcap").exists()
    assert main(["identify", "motor", str(csv), "--out", str(out), "--force"]) == 0
    assert not (out / "run.mcap").exists() and not (out / "run.json").exists()
    assert json.loads((out / "params.json").read_text())["J_M"]["value"] > 0
    # a folder of other files is refused, not wiped
    other = tmp_path / "photos"
    other.mkdir()
    (other / "cat.jpg").write_bytes(b"\xff\xd8")
    assert main(["identify", "motor", str(csv), "--out", str(other)]) == 2
    assert (other / "cat.jpg").exists()


def _modes(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): stat.S_IMODE(p.stat().st_mode)
            for p in [folder, *folder.rglob("*")]}


def test_outputs_have_the_modes_of_an_ordinary_write(tmp_path, capsys):
    from motor_sessions import record, write_csv

    from twr.common import files

    old = os.umask(0o022)
    try:
        files.FILE_MODE, files.DIR_MODE = 0o644, 0o755  # what the module read at import
        rec, _ = record(1, "quick")
        write_csv(tmp_path / "rig.csv", rec)
        assert main(["identify", "motor", str(tmp_path / "rig.csv"), "--out", str(tmp_path / "rep")]) == 0
        assert main(["log", "sim:twip?fast=1", "--out", str(tmp_path / "x.mcap"), "--duration", "0.5",
                     "--quiet"]) == 0
        assert main(["export", str(tmp_path / "x.mcap"), "--csv", str(tmp_path / "csv")]) == 0
    finally:
        os.umask(old)
    for folder in ("rep", "csv"):
        modes = _modes(tmp_path / folder)
        assert modes["."] == 0o755
        assert {m for k, m in modes.items() if k != "."} == {0o644}, modes
    assert stat.S_IMODE((tmp_path / "x.mcap").stat().st_mode) == 0o644
