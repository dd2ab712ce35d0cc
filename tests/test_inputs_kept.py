"""No command destroys its own input (#29, items 1-4): an output folder that holds an
input, an output file that is an input, the working directory as a report folder; and
`twr recover` keeps every readable chunk after a damaged one."""

import json
import os
from io import BytesIO

import pytest

from conftest import refused, run_twr


@pytest.fixture
def motor_dir(tmp_path):
    """An identification folder as `twr identify run` leaves it (the contents never matter:
    the check comes before any work)."""
    d = tmp_path / "motor"
    d.mkdir()
    for name in ("params.json", "run.mcap", "report.md", "report.html"):
        (d / name).write_text("{}")
    return d


@pytest.mark.parametrize("what", ["wheel-pid", "twip", "sofc"])
def test_design_refuses_an_out_folder_that_holds_its_motor_file_even_with_force(motor_dir, what):
    before = sorted(p.name for p in motor_dir.iterdir())
    res = run_twr("design", what, "--motor", motor_dir / "params.json", "--out", motor_dir, "--force")
    refused(res, "--out", "holds the input", "params.json")
    assert sorted(p.name for p in motor_dir.iterdir()) == before


def test_design_refuses_an_out_folder_that_holds_its_robot_file(motor_dir, tmp_path):
    robot = tmp_path / "out" / "robot.toml"
    robot.parent.mkdir()
    robot.write_text("body_mass_kg = 1.0\n")
    res = run_twr("design", "twip", "--motor", motor_dir / "params.json", "--robot", robot,
                  "--out", robot.parent, "--force")
    refused(res, "holds the input", "robot.toml")
    assert robot.read_text() == "body_mass_kg = 1.0\n"


def test_an_output_file_that_is_an_input_is_refused_even_with_force(tmp_path):
    csv = tmp_path / "in.csv"
    text = "t,ax,ay,az,gx,gy,gz\n" + "".join(f"{i / 100},0,0,9.8,0,0,0\n" for i in range(200))
    csv.write_text(text)
    cal = tmp_path / "c.json"
    cal.write_text("{}")
    from twr.design.result import gains_fields

    gains = tmp_path / "gains.json"
    gains_text = json.dumps(gains_fields("pid", kp=300.0, ki=900.0))
    gains.write_text(gains_text)
    link = tmp_path / "alias.csv"
    os.symlink(csv, link)
    for argv in (["calibrate", "apply", cal, csv, "--out", csv, "--force"],
                 ["calibrate", "apply", cal, csv, "--out", link, "--force"],  # the same file by another name
                 ["calibrate", "apply", cal, csv, "--out", cal, "--force"],
                 ["fuse", csv, "--out", csv, "--force"],
                 ["calibrate", "imu", csv, "--out", csv, "--force"],
                 ["calibrate", "export", cal, "--c-header", cal, "--force"],
                 ["design", "upload", gains, "sim:twip", "--log", gains, "--force"]):
        refused(run_twr(*argv), "is the input", "choose another name")
    assert csv.read_text() == text and cal.read_text() == "{}"
    assert gains.read_text() == gains_text


def test_the_working_directory_as_a_report_folder_is_refused_before_any_work(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    (work / "notes.txt").write_text("mine")
    for argv in (["reproduce", "thesis", "--quick", "--out", ".", "--force"],
                 ["reproduce", "thesis", "--quick", "--out", str(tmp_path), "--force"],  # holds the cwd
                 ["design", "twmr", "--out", ".", "--force"]):
        res = run_twr(*argv, cwd=work, process=True)
        refused(res, "--out", "working directory")
    assert [p.name for p in work.iterdir()] == ["notes.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]


def _chunks(data: bytes):
    """(start offset, length, message count) of each chunk of a finished log, by its index."""
    from mcap.reader import make_reader
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    summary = make_reader(BytesIO(data)).get_summary()
    out = []
    for ci in summary.chunk_indexes:
        piece = data[:8] + data[ci.chunk_start_offset:ci.chunk_start_offset + ci.chunk_length]
        n = 0
        try:
            for rec in StreamReader(BytesIO(piece), validate_crcs=True).records:
                n += isinstance(rec, Message)
        except Exception:  # the piece ends without a footer
            pass
        out.append((ci.chunk_start_offset, ci.chunk_length, n))
    return out


def test_recover_keeps_every_chunk_after_a_damaged_one_and_says_what_it_skipped(tmp_path):
    from mcap.reader import make_reader

    log = tmp_path / "run.mcap"
    res = run_twr("log", "sim:twip?fast=1", "--out", log, "--duration", "6", "--quiet")
    assert res.returncode == 0, res.stderr
    data = bytearray(log.read_bytes())
    chunks = _chunks(bytes(data))
    total = sum(n for *_, n in chunks)
    assert len(chunks) >= 4
    # 100 bytes flipped in the middle of the second chunk
    start, length, hit = chunks[1]
    at = start + length // 2
    for i in range(at, at + 100):
        data[i] ^= 0xFF
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    fixed = tmp_path / "fixed.mcap"
    res = run_twr("recover", broken, "--out", fixed)
    assert res.returncode == 0, res.stderr
    kept = sum(1 for _ in make_reader(open(fixed, "rb")).iter_messages())
    # ground truth: every message but those of the damaged chunk
    assert kept == total - hit, (kept, total, hit)
    assert f"{kept} messages" in res.stdout
    warn = [line for line in res.stderr.splitlines() if "warning: skipped" in line]
    assert len(warn) == 1, res.stderr
    assert f"{length:,} damaged bytes at offset {start:,}" in warn[0]
    assert "messages between" in warn[0] and " s and " in warn[0]
