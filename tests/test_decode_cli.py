"""`twr decode` and `twr demo` driven as a user drives them."""

import csv
import json
import shutil
import subprocess

from twr.link.catalog import example_fields

from twr import link


def _capture(tmp_path, dialect="binary", n=50, drop=()):
    data = b"".join(link.encode(name, example_fields(name, i), seq=i, t_us=1000 * i, dialect=dialect)
                    for i in range(n) for name in ("imu_raw", "encoders", "motor") if i not in drop)
    path = tmp_path / f"cap.{dialect}"
    path.write_bytes(b"\x55garbage\x00" + data)
    return path, data


def test_decode_json_counts(twr, tmp_path):
    path, _ = _capture(tmp_path, drop={10, 11, 30})
    r = twr("decode", path, "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["frames"] == 3 * 47
    assert out["by_message"] == {"imu_raw": 47, "encoders": 47, "motor": 47}
    assert out["lost"] == 3 * 3
    assert out["crc_errors"] == 0 and out["framing_errors"] == 1
    assert out["dialect"] == "binary"


def test_decode_text_table_and_csv(twr, tmp_path):
    path, _ = _capture(tmp_path, dialect="text")
    r = twr("decode", path, "--dialect", "text", "--csv", tmp_path / "csv")
    assert r.returncode == 0, r.stderr
    assert "encoders" in r.stdout and "crc_errors 0" in r.stdout
    rows = list(csv.reader(open(tmp_path / "csv" / "motor.csv")))
    assert rows[0] == ["seq", "t_us", "duty_left", "duty_right", "current_left", "current_right"]
    assert len(rows) == 51
    want = example_fields("motor", 7)
    assert [float(x) for x in rows[8][2:]] == [want[k] for k in rows[0][2:]]
    assert rows[8][:2] == ["7", "7000"]


def test_decode_wrong_dialect_fails_clearly(twr, tmp_path):
    path, _ = _capture(tmp_path, dialect="text")
    r = twr("decode", path, "--dialect", "binary")
    assert r.returncode != 0
    assert r.stderr.count("\n") == 1 and "no valid binary frame" in r.stderr


def test_decode_missing_empty_and_truncated(twr, tmp_path):
    r = twr("decode", tmp_path / "nope.bin")
    assert r.returncode != 0 and r.stderr.count("\n") == 1 and "no such file" in r.stderr
    empty = tmp_path / "empty.bin"
    empty.write_bytes(b"")
    r = twr("decode", empty)
    assert r.returncode != 0 and r.stderr.count("\n") == 1 and "empty" in r.stderr
    cut = tmp_path / "cut.bin"
    cut.write_bytes(link.encode("motor", example_fields("motor"))[:-5])
    r = twr("decode", cut)
    assert r.returncode != 0 and r.stderr.count("\n") == 1 and "no valid" in r.stderr
    assert "Traceback" not in r.stderr


def test_decode_truncated_tail_warns_but_keeps_what_decoded(twr, tmp_path):
    path, data = _capture(tmp_path)
    path.write_bytes(data[:-7])
    r = twr("decode", path, "--json")
    assert r.returncode == 0
    assert json.loads(r.stdout)["frames"] == 3 * 50 - 1
    assert "incomplete frame" in r.stderr


def test_demo_round_trips_and_logs_a_virtual_twip(twr, tmp_path):
    out = tmp_path / "demo.mcap"
    out.write_bytes(b"an earlier demo's log")  # a second run replaces the demo's own outputs
    (tmp_path / "demo-motor").mkdir()
    (tmp_path / "demo-motor" / "params.json").write_text("{}")
    r = twr("demo", "--out", out, "--log-seconds", "3")
    assert r.returncode == 0, r.stderr
    assert "identical to what was sent" in r.stdout and "MISMATCH" not in r.stdout
    text = " ".join(r.stdout.split())  # rich wraps long lines
    assert "every frame received is in it" in text and "demo.mcap" in text
    assert "IMU calibration of the virtual twip" in text
    assert "J_M" in text and "recovered" in text and (tmp_path / "demo-motor" / "report.html").exists()
    # each parameter judged by its own reported uncertainty, its error printed (#29 item 11)
    assert "recovered within their reported uncertainty" in text and "OUTSIDE" not in text
    assert text.count("reported standard deviations") == 3
    assert out.stat().st_size > 10000


def test_console_script_help():
    exe = shutil.which("twr")
    if exe is None:
        import pytest
        pytest.skip("the twr console script is not on PATH (package not installed)")
    r = subprocess.run([exe, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "decode" in r.stdout
    r = subprocess.run([exe, "decode", "--help"], capture_output=True, text=True)
    assert "--dialect" in r.stdout and "[us]" in r.stdout
