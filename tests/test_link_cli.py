"""`twr info`, `twr ports` and `twr bt setup` against virtual devices on real ports."""

import json

import serial
from conftest import run_twr, start_sim, stop_sim


def test_info_identifies_the_due_robot_and_its_rates():
    sim, port = start_sim("twmr", "--seed", "2")
    try:
        r = run_twr("info", port, "--json", "--seconds", "2")
    finally:
        stop_sim(sim)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["hello"]["robot"] == "twmr" and info["hello"]["board"] == "arduino-due"
    assert info["dialect"] == "text" and info["rtt_ms"] is not None  # commands answered in text
    assert abs(info["rates_hz"]["imu_raw"] - 50) < 5 and abs(info["rates_hz"]["twmr_pose"] - 20) < 3


def test_ports_marks_bluetooth_ones(monkeypatch):
    from serial.tools import list_ports_common
    from twr.link import bluetooth

    def fake(device, desc, hwid):
        p = list_ports_common.ListPortInfo(device, skip_link_detection=True)
        p.description, p.hwid = desc, hwid
        return p

    ports = [fake("/dev/rfcomm0", "n/a", "n/a"), fake("/dev/ttyUSB0", "CP2102 USB to UART", "USB VID:PID=10C4:EA60"),
             fake("COM7", "Standard Serial over Bluetooth link (COM7)", r"BTHENUM\{00001101}")]
    monkeypatch.setattr("serial.tools.list_ports.comports", lambda: ports)
    got = {p["port"]: p["bluetooth"] for p in bluetooth.list_ports()}
    assert got == {"/dev/rfcomm0": True, "/dev/ttyUSB0": False, "COM7": True}
    r = run_twr("ports", "--json")
    assert r.returncode == 0 and isinstance(json.loads(r.stdout), list)


def test_bt_setup_configures_an_hc05_and_verifies_it():
    sim, port = start_sim("twip", "--hc05", "--at")
    try:
        r = run_twr("bt", "setup", port, "--name", "TWIP-07", "--baud", "57600", "--pin", "2468")
        assert r.returncode == 0, r.stderr
        assert "NAME:TWIP-07" in r.stdout and "Power-cycle" in r.stdout
        with serial.Serial(port, 38400, timeout=0.3) as s:  # read the module's settings back
            s.write(b"AT+UART?\r\nAT+PSWD?\r\nAT+NAME?\r\n")
            back = s.read(80)
        assert back == b"+UART:57600,0,0\r\nOK\r\n+PSWD:2468\r\nOK\r\n+NAME:TWIP-07\r\nOK\r\n"
    finally:
        stop_sim(sim)


def test_bt_setup_says_how_to_enter_at_mode():
    sim, port = start_sim("twip", "--hc05")  # data mode: the module does not answer AT
    try:
        r = run_twr("bt", "setup", port, "--name", "X")
    finally:
        stop_sim(sim)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "not in AT mode" in r.stderr and "KEY" in r.stderr
    r = run_twr("bt", "setup", port, "--name", "X", "--pin", "12ab")
    assert r.returncode == 2 and "4 digits" in r.stderr
