"""No recording is lost or deleted: inputs are never replaced, interrupted runs keep what
they recorded, one --force rule for every command that writes, logs finished on every path."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from conftest import RUN_DIR, run_twr, start_sim, stop_sim

from test_outputs import _commands, inputs  # noqa: F401  (the fixture and the table of commands)

from twr.link.mcaplog import read_records


def _topics(path):
    return {item[1].topic for item in read_records(path) if isinstance(item, tuple)}


def test_identify_motor_into_the_folder_that_holds_its_input_is_refused_and_deletes_nothing(tmp_path):
    from motor_sessions import record, write_csv

    rec, _ = record(1, "quick")
    run = tmp_path / "run"
    run.mkdir()
    write_csv(run / "rig.csv", rec)
    (run / "run.json").write_text("{}")
    for extra in ((), ("--force",)):
        r = run_twr("identify", "motor", run / "rig.csv", "--out", run, *extra)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "holds the input" in r.stderr and "another folder" in r.stderr
    assert sorted(p.name for p in run.iterdir()) == ["rig.csv", "run.json"]


def test_an_interrupted_identify_run_keeps_a_finished_partial_log_that_identify_motor_reads(tmp_path):
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "twr", "identify", "run", "sim:motor-rig?speed=16",
                          "--protocol", "quick", "--out", str(out)], cwd=RUN_DIR,
                         stderr=subprocess.PIPE, text=True)
    lines = []
    for line in p.stderr:  # the readiness signal: a third of the protocol is done
        lines.append(line)
        m = re.search(r"step (\d+)/", line)
        if m and int(m.group(1)) >= 8:
            break
    p.send_signal(signal.SIGINT)
    rest = p.communicate(timeout=30)[1]
    assert p.returncode == 130, lines + [rest]
    assert "kept the partial log" in rest and "step " in rest and "twr identify motor" in rest
    run = json.loads((out / "run.json").read_text())
    assert run["complete"] is False and run["samples"] > 100 and "% of the quick protocol" in run["reached"]
    assert "/motor-rig/motor_sample" in _topics(out / "run.mcap")  # finished: read without tolerance
    r = run_twr("identify", "motor", out / "run.mcap", "--out", tmp_path / "fit")
    assert r.returncode in (0, 2), r.stderr
    if r.returncode == 2:  # too little of the protocol: one line saying what is missing, last,
        # after any progress lines of the stages that did fit (a run cut later gets further)
        lines = r.stderr.splitlines()
        errors = [line for line in lines if "error:" in line]
        assert errors == lines[-1:] and "Traceback" not in r.stderr, r.stderr
        assert all(line.startswith("twr identify: ") for line in lines), r.stderr
    else:
        assert (tmp_path / "fit" / "params.json").exists()


def test_identify_run_keeps_the_log_when_the_rig_goes_away_midway(tmp_path):
    out = tmp_path / "run"
    r = run_twr("identify", "run", "sim:motor-rig?fast=1&vanish=20", "--protocol", "quick", "--out", out)
    assert r.returncode == 2 and "went away" in r.stderr, r.stderr
    assert "kept the partial log" in r.stderr
    run = json.loads((out / "run.json").read_text())
    assert run["complete"] is False and 1500 < run["samples"] < 2200  # 20 s at 100 Hz
    assert "/motor-rig/motor_sample" in _topics(out / "run.mcap")


def test_calibrate_live_that_times_out_keeps_the_raw_session_to_refit(tmp_path):
    out = tmp_path / "calib.json"
    r = run_twr("calibrate", "live", "sim:twip?fast=1&poses=4", "--out", out, "--timeout", "4")
    assert r.returncode == 2 and "--timeout" in r.stderr, r.stderr
    session = tmp_path / "calib.session.mcap"
    assert "the raw session is kept in" in r.stderr and str(session) in r.stderr
    assert not out.exists()
    assert "/twip/imu_raw" in _topics(session)
    # it is a log like any other: the fit reads it (and says what it lacks)
    r = run_twr("calibrate", "imu", session, "--out", tmp_path / "again.json")
    assert r.returncode in (0, 2) and "Traceback" not in r.stderr, r.stderr
    if r.returncode == 2:  # too few poses were held before the timeout: it says so in its last line
        assert r.stderr.strip().splitlines()[-1].startswith("twr calibrate: error:"), r.stderr


def test_every_command_that_writes_refuses_an_existing_output_without_force(inputs, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    commands = _commands(inputs, out) + [
        (["reproduce", "thesis", "--out", out / "thesis"], "--out"),
        (["design", "twip", "--motor", inputs["cal"], "--out", out / "design"], "--out"),
        (["design", "wheel-pid", "--motor", inputs["cal"], "--out", out / "design"], "--out"),
        (["plot", inputs["mcap"], "--out", out / "x.png"], "--out"),
        (["calibrate", "live", "sim:twip?fast=1", "--out", out / "new.json", "--session", out / "s.mcap"],
         "--session"),
    ]
    for argv, flag in commands:
        if argv[0] == "demo":
            continue  # the demo writes only its own outputs and replaces them on every run
        target = argv[argv.index(flag) + 1]
        if target.suffix:
            target.write_bytes(b"precious")
        else:
            target.mkdir(exist_ok=True)
            (target / "keep.txt").write_bytes(b"precious")
        r = run_twr(*argv)
        assert r.returncode == 2 and "add --force to replace it" in r.stderr, (argv, r.stderr)
        kept = target if target.suffix else target / "keep.txt"
        assert kept.read_bytes() == b"precious", argv


def test_a_logger_started_before_the_robot_waits_for_it(tmp_path):
    """A pty nobody answers on, then a robot switched on: `twr log` says it is waiting and
    logs the robot once it speaks, instead of giving up after 3 s."""
    import pty
    import threading

    from twr.sim_devices.device import Device

    master, slave = pty.openpty()
    name = os.ttyname(slave)
    out = tmp_path / "late.mcap"
    p = subprocess.Popen([sys.executable, "-m", "twr", "log", name, "--out", str(out), "--duration", "5",
                          "--quiet"], cwd=RUN_DIR, stderr=subprocess.PIPE, text=True)
    first = p.stderr.readline()
    assert "waiting for the device" in first and "Ctrl-C" in first, first
    stop = threading.Event()

    def robot():  # switched on now: answers pings and streams in real time
        import select

        dev = Device("twip")
        while not stop.is_set():
            r, _, _ = select.select([master], [], [], 0.02)
            if r:
                try:
                    dev.receive(os.read(master, 4096))
                except OSError:
                    return
            for _, frame in dev.advance(0.02):
                os.write(master, frame)

    t = threading.Thread(target=robot, daemon=True)
    t.start()
    try:
        rest = p.communicate(timeout=30)[1]
    finally:
        stop.set()
        t.join(2)
        os.close(slave)
        os.close(master)
    assert p.returncode == 0, rest
    assert "/twip/twip_state" in _topics(out)


def test_a_logger_with_no_device_until_its_duration_ends_says_why_and_writes_nothing(tmp_path):
    import pty

    master, slave = pty.openpty()  # a port nobody ever answers on
    try:
        r = run_twr("log", os.ttyname(slave), "--out", tmp_path / "x.mcap", "--duration", "4")
    finally:
        os.close(slave)
        os.close(master)
    assert r.returncode == 2
    assert "waiting for the device" in r.stderr.splitlines()[0]
    last = r.stderr.strip().splitlines()[-1]
    assert "no valid frames in 4 s" in last and "nothing received" in last, last
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.skipif(os.geteuid() != 0 or not sys.platform.startswith("linux"),
                    reason="needs root to open the pty as another user (TIOCEXCL lets root in)")
def test_a_plain_second_opener_of_the_logged_tty_is_refused(tmp_path):
    sim, port = start_sim("twip", "--pty")
    out = tmp_path / "x.mcap"
    log = subprocess.Popen([sys.executable, "-m", "twr", "log", port, "--out", str(out), "--duration", "3",
                            "--quiet"], cwd=RUN_DIR, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while not (out.exists() and out.stat().st_size > 0) and time.monotonic() < deadline:
            time.sleep(0.02)  # the logger has its hello: it holds the port
        os.chmod(port, 0o666)
        probe = ("import os, serial\nos.setgid(65534); os.setuid(65534)\n"
                 f"try:\n    serial.Serial({port!r}, 115200)\nexcept serial.SerialException as e:\n"
                 "    print('refused', e)\nelse:\n    print('opened')\n")
        r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=20)
        assert r.stdout.startswith("refused") and "busy" in r.stdout.lower(), r.stdout + r.stderr
        assert log.wait(timeout=30) == 0, log.stderr.read()
    finally:
        if log.poll() is None:
            log.kill()
        stop_sim(sim)
    s = {k: v for k, v in json.loads(json.dumps(_link_stats(out))).items()}
    assert s["lost"] == 0 and s["crc_errors"] == 0


def _link_stats(path):
    last = None
    for item in read_records(path):
        if isinstance(item, tuple) and item[1].topic == "/link/stats":
            last = json.loads(item[2].data)
    return last


def test_a_log_writer_that_fails_to_start_closes_its_file(tmp_path, monkeypatch):
    from mcap.writer import Writer

    from twr.link.mcaplog import McapLog

    opened = []
    real_open = open

    def spy(*a, **k):
        f = real_open(*a, **k)
        opened.append(f)
        return f

    def broken(self, *a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(Writer, "start", broken)
    monkeypatch.setattr("builtins.open", spy)
    with pytest.raises(OSError, match="disk full"):
        McapLog(tmp_path / "x.mcap", "twip", {})
    assert opened and all(f.closed for f in opened)


def test_a_virtual_device_whose_capture_cannot_open_leaves_ctrl_c_working(tmp_path):
    from twr.sim_devices.ports import Serving, make_link, serve

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(OSError):
        serve(make_link("twip", {}), None, Serving(fast=True, duration=0.1, capture=tmp_path / "no" / "x.bin"))
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
