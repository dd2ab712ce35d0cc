"""The HC-05's AT mode answers as the module's AT command set documents."""

import signal
import subprocess
import sys
import time

import serial
from conftest import RUN_DIR
from twr.sim_devices.hc05 import Hc05

from twr import link

SESSION = [  # (sent, expected reply), from the HC-03/05 AT command set
    ("AT", "OK\r\n"),
    ("AT+VERSION?", "+VERSION:2.0-20100601\r\nOK\r\n"),
    ("AT+NAME?", "+NAME:HC-05\r\nOK\r\n"),
    ("AT+NAME=TWIP-01", "OK\r\n"),
    ("AT+NAME?", "+NAME:TWIP-01\r\nOK\r\n"),
    ("AT+UART?", "+UART:9600,0,0\r\nOK\r\n"),
    ("AT+UART=115200,0,0", "OK\r\n"),
    ("AT+UART=115201,0,0", "ERROR:(12)\r\n"),
    ("AT+UART=115200,3,0", "ERROR:(13)\r\n"),
    ("AT+UART?", "+UART:115200,0,0\r\nOK\r\n"),
    ("AT+PSWD?", "+PSWD:1234\r\nOK\r\n"),
    ("AT+PSWD=0000", "OK\r\n"),
    ("AT+PIN?", '+PIN:"0000"\r\nOK\r\n'),
    ("AT+PSWD=12345678901234567", "ERROR:(10)\r\n"),
    ("AT+ROLE?", "+ROLE:0\r\nOK\r\n"),
    ("AT+ROLE=5", "ERROR:(11)\r\n"),
    ("AT+ROLE=1", "OK\r\n"),
    ("AT+BOGUS", "ERROR:(0)\r\n"),
    ("hello", "ERROR:(0)\r\n"),
    ("AT+ORGL", "OK\r\n"),
    ("AT+NAME?", "+NAME:HC-05\r\nOK\r\n"),
]


def test_scripted_at_session():
    m = Hc05(at_mode=True)
    assert m.baud == 38400
    for sent, want in SESSION:
        to_device, reply = m.from_pc(sent.encode() + b"\r\n")
        assert (to_device, reply.decode()) == (b"", want), sent
    assert m.from_pc(b"AT+UART=57600,0,0\r\nAT+RESET\r\n")[1] == b"OK\r\nOK\r\n"
    assert m.mode == "data" and m.baud == 57600
    assert m.from_pc(b"AT\r\n") == (b"AT\r\n", b"")  # data mode: passed to the device


def test_data_mode_sends_in_bursts():
    m = Hc05()
    out = [(t, m.to_pc(b"x" * 10, t)) for t in [k * 0.001 for k in range(200)]]
    bursts = [t for t, b in out if b]
    gaps = [b - a for a, b in zip(bursts, bursts[1:])]
    assert sum(len(b) for _, b in out) >= 10 * 200 - 10 * 31
    assert min(gaps) >= 0.0099 and max(gaps) <= 0.031


def test_hc05_in_front_of_a_device_over_the_pty():
    proc = subprocess.Popen([sys.executable, "-m", "twr", "sim", "twmr", "--hc05", "--at"], cwd=RUN_DIR,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = proc.stdout.readline().split(" ", 1)[1].strip()
        with serial.Serial(path, 38400, timeout=0.2) as port:
            port.write(b"AT+NAME?\r\n")
            assert port.read(20) == b"+NAME:HC-05\r\nOK\r\n"
            port.write(b"AT+RESET\r\n")
            assert port.read(4) == b"OK\r\n"
            port.baudrate = 115200  # data mode runs at the module's UART setting
            dec = link.Decoder()
            end = time.monotonic() + 5
            got = []
            while time.monotonic() < end and not any(m.name == "twmr_pose" for m in got):
                got += dec.feed(port.read(4096))
            assert any(m.name == "twmr_pose" for m in got) and dec.dialect == "text"
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=10)
