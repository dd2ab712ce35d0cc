"""`twr log` against virtual devices on real ports, and the MCAP it writes."""

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, RUN_DIR, loopback, mcap_messages, run_twr, start_sim, stop_sim, wait_for_flushes
from mcap.reader import make_reader
from twr.sim_devices.device import boot_rates

from twr import link


def test_log_over_a_pty_keeps_every_message_at_the_task_rates(tmp_path):
    cap, out = tmp_path / "sent.bin", tmp_path / "twip.mcap"
    sim, port = start_sim("twip", "--seed", "5", "--capture", cap)
    try:
        r = run_twr("log", port, "--out", out, "--duration", "6", "--json")
    finally:
        stop_sim(sim)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["robot"] == "twip" and summary["crc_errors"] == summary["lost"] == 0
    from twr.link.logger import LogSummary

    saved = tmp_path / "summary.json"  # the summary a script keeps reads back whole
    saved.write_text(r.stdout)
    assert LogSummary.load(saved).to_dict() == summary
    truth = json.loads(Path(str(cap) + ".json").read_text())
    assert truth["bytes_lost_on_wire"] == 0
    ch = mcap_messages(out)
    raw = b"".join(body for _, _, body in ch["/twip/raw"])
    # every byte the device sent from the moment the port was opened (opening a serial
    # port flushes what was queued before), in order
    start = cap.read_bytes().find(raw)
    assert start >= 0 and len(raw) > 30000
    sent = link.Decoder().feed(raw)
    rates = boot_rates("twip")
    for name in rates:
        logged = [body for _, _, body in ch[f"/twip/{name}"]]
        assert [m["seq"] for m in logged] == [m.seq for m in sent if m.name == name]
        if len(logged) >= 3:
            span_s = (logged[-1]["t_us"] - logged[0]["t_us"]) / 1e6
            rate = (len(logged) - 1) / span_s
            assert abs(rate - rates[name]) / rates[name] < 0.02
    assert len(ch["/link/stats"]) >= 5
    # publish_time is device time mapped to host time: within a few ms of arrival
    lag = [(lt - pt) / 1e6 for lt, pt, _ in ch["/twip/imu_raw"][-50:]]
    assert max(abs(x) for x in lag) < 50
    with open(out, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert meta["twr"]["robot"] == "twip" and meta["twr"]["port"] == port


def test_second_reader_typescript_mcap_core(tmp_path):
    node = shutil.which("node")
    reader = ROOT / "tests" / "mcap_ts"
    if node is None or not (reader / "node_modules" / "@mcap" / "core").is_dir():
        pytest.skip("node or @mcap/core absent (cd tests/mcap_ts && npm ci)")
    out = tmp_path / "log.mcap"
    r = run_twr("log", "sim:twip?seed=1", "--out", out, "--duration", "2", "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    ts = subprocess.run([node, str(reader / "read.js"), str(out)], capture_output=True, text=True,
                        timeout=60)
    assert ts.returncode == 0, ts.stderr
    got = json.loads(ts.stdout)
    assert got["footer"] and got["metadata"]["twr"]["robot"] == "twip"
    counts = {t.split("/")[-1]: v["count"] for t, v in got["topics"].items()
              if v["encoding"] == "json" and t.startswith("/twip/")}
    assert counts == summary["by_message"]
    assert all(v["schema_encoding"] == "jsonschema" for t, v in got["topics"].items()
               if v["encoding"] == "json")
    with open(out, "rb") as f:  # both readers agree on every channel's count
        ours = {}
        for _, ch, _ in make_reader(f).iter_messages():
            ours[ch.topic] = ours.get(ch.topic, 0) + 1
    assert ours == {t: v["count"] for t, v in got["topics"].items()}


def test_logger_error_counters_equal_the_devices_ground_truth(tmp_path):
    cap, out = tmp_path / "sent.bin", tmp_path / "faulty.mcap"
    sim, port = start_sim("twip", "--boot-on-open", "--seed", "8", "--capture", cap, "--flip-bits", "0.0004",
                     "--drop-bytes", "0.0005", "--burst-loss", "0.005", "--duration", "5")
    try:
        r = run_twr("log", port, "--out", out, "--no-reconnect", "--json", "--duration", "30")
    finally:
        stop_sim(sim)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert "went away" in summary["stopped"] and "went away" in r.stderr
    truth = json.loads(Path(str(cap) + ".json").read_text())
    assert truth["bytes_lost_on_wire"] == 0
    rx = truth["receiver"]
    assert rx["lost"] > 10 and rx["crc_errors"] > 5
    for key in ("frames", "lost", "crc_errors", "framing_errors", "by_message"):
        assert summary[key] == rx[key], key
    mcap_messages(out)  # the file was finished although the device vanished


def test_a_ping_in_flight_at_the_end_is_answered_not_counted_lost(tmp_path):
    """A device at a tenth of real time answers in ~70 ms of host time, so the last
    heartbeat is always in flight when the duration ends (the QEMU image's log once read
    49 pongs for 50 pings): the logger waits for it, without pinging, well inside a second."""
    out = tmp_path / "slow.mcap"
    r = run_twr("log", "sim:twmr?speed=0.1", "--out", out, "--duration", "1.5", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["pongs_received"] == s["pings_sent"] >= 7 and s["pings_pending"] == 0, s
    assert s["duration_s"] < 1.5 + 0.5, s
    last = mcap_messages(out)["/link/stats"][-1][2]
    assert last["pongs_received"] == last["pings_sent"] == s["pings_sent"], last


def test_tcp_disconnect_gives_one_gap_and_no_duplicate(tmp_path):
    out = tmp_path / "tcp.mcap"
    sim, port = start_sim("motor-rig", "--tcp", loopback(), "--disconnect-at", "2.0")
    try:
        r = run_twr("log", port, "--out", out, "--duration", "5", "--json")
    finally:
        stop_sim(sim)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["reconnects"] == 1 and len(s["gaps"]) == 1 and s["duplicates"] == 0
    assert s["gaps"][0]["end_s"] - s["gaps"][0]["start_s"] < 1.0
    seqs = [b["seq"] for _, _, b in mcap_messages(out)["/motor-rig/motor_sample"]]
    assert all(b > a for a, b in zip(seqs, seqs[1:]))  # strictly increasing: none twice
    assert s["lost"] == s["lost_by_message"].get("motor_sample", 0) + sum(
        v for k, v in s["lost_by_message"].items() if k != "motor_sample")


def test_sigkill_then_recover_keeps_all_but_the_last_second(tmp_path):
    out, fixed = tmp_path / "killed.mcap", tmp_path / "fixed.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "twr", "log", "sim:twip?seed=4", "--out", str(out),
                             "--quiet"], cwd=RUN_DIR, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for_flushes(out, 3, proc)
    killed_ns = time.time_ns()
    proc.kill()
    proc.communicate(timeout=10)
    r = run_twr("export", out, "--csv", tmp_path / "csv")
    assert r.returncode == 2 and "twr recover" in r.stderr and r.stderr.count("\n") == 1
    r = run_twr("recover", out, "--out", fixed)
    assert r.returncode == 0, r.stderr
    ch = mcap_messages(fixed)
    last_ns = max(lt for lt, _, _ in ch["/twip/imu_raw"])
    assert (killed_ns - last_ns) / 1e9 < 1.3  # at most the last second (+ scheduling slack)
    assert len(ch["/twip/imu_raw"]) > 200


def test_export_writes_one_csv_per_channel_in_si_with_both_clocks(tmp_path):
    out = tmp_path / "log.mcap"
    r = run_twr("log", "sim:motor-rig?seed=3", "--out", out, "--duration", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    r = run_twr("export", out, "--csv", tmp_path / "csv", "--topics", "motor_sample", "/link/stats")
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in (tmp_path / "csv").iterdir())
    assert files == ["link_stats.csv", "motor-rig_motor_sample.csv"]
    lines = (tmp_path / "csv" / "motor-rig_motor_sample.csv").read_text().splitlines()
    assert lines[0] == "host_time_s,device_time_s,publish_time_s,seq,duty,current,count,supply_v"
    rows = [line.split(",") for line in lines[1:]]
    dt = [float(b[1]) - float(a[1]) for a, b in zip(rows, rows[1:])]
    assert len(dt) > 150 and all(abs(d - 0.01) < 1e-6 for d in dt[1:])  # device clock [s], 100 Hz
    # idle rig: duty 0, its 12 V supply as it measures it (#32: the divider on the 12-bit ADC, 8.9 mV a count)
    assert all(float(r[4]) == 0.0 and abs(float(r[7]) - 12.0) < 3.3 / 4096 * 11 for r in rows)


def test_log_bad_input_is_one_line_and_leaves_nothing(tmp_path):
    out = tmp_path / "x.mcap"
    r = run_twr("log", "/dev/does-not-exist", "--out", out)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no such port" in r.stderr
    r = run_twr("log", "sim:twip", "--out", tmp_path / "missing" / "x.mcap")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "does not exist" in r.stderr
    r = run_twr("log", "sim:twip", "--out", tmp_path)
    assert r.returncode == 2 and "directory" in r.stderr
    sim, port = start_sim("twip")
    try:
        r = run_twr("log", port, "--out", out, "--baud", "9600")
    finally:
        stop_sim(sim)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "no valid frames in 3 s" in r.stderr and "--baud" in r.stderr and "9600" in r.stderr
    not_mcap = tmp_path / "notes.txt"
    not_mcap.write_text("hello")
    r = run_twr("export", not_mcap, "--csv", tmp_path / "csv")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not an MCAP" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
