"""Host-clock pacing of the virtual devices' wire (issue #12: measured here, not in a test).

    python benchmarks/bench_pacing.py [--seconds 5]

A virtual twip asked for imu_raw at 1 kHz (~25 kB/s, more than the line carries) is read
for a few seconds of wall time over a pseudo-terminal at 115200 and 9600 baud and over
TCP; each row is the bytes per second of wall time beside the line's nominal rate
(baud / 10: 8N1), the peer any real UART is held to.  The suite checks the same rate in
device time (tests/test_sim_ports.py), which a loaded host cannot make pass or fail.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time

import serial

from twr import link
from twr.link.transport import SocketTransport


def _start(*args: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "twr", "sim", "twip", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if not line.startswith("port: "):
        proc.kill()
        raise SystemExit(f"twr sim did not start: {proc.stderr.read()}")
    return proc, line.split(" ", 1)[1].strip()


def measure(kind: str, baud: int, seconds: float) -> float:
    args = ["--baud", str(baud)] + (["--tcp", "127.0.0.1:0"] if kind == "tcp" else [])
    proc, where = _start(*args)
    try:
        if kind == "tcp":
            port = SocketTransport(where)
            read, write = (lambda: port.read(0.05)), port.write
        else:
            port = serial.Serial(where, baud, timeout=0.05)
            read, write = (lambda: port.read(8192)), port.write
        write(link.encode("set_stream_rate", {"msg_id": 0x03, "rate_hz": 1000.0}))
        end = time.monotonic() + 0.5  # the TX ring fills; then the line is the limit
        while time.monotonic() < end:
            read()
        n, t0 = 0, time.monotonic()
        while time.monotonic() - t0 < seconds:
            n += len(read())
        rate = n / (time.monotonic() - t0)
        port.close()
        return rate
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=5.0)
    seconds = ap.parse_args().seconds
    print("| wire | baud | nominal [B/s] | measured [B/s] | vs nominal |")
    print("|---|---:|---:|---:|---:|")
    for kind, baud in (("pty", 115200), ("pty", 9600), ("tcp", 115200)):
        rate = measure(kind, baud, seconds)
        print(f"| {kind} | {baud} | {baud / 10:,.0f} | {rate:,.0f} | {rate / (baud / 10):.3f} |",
              flush=True)


if __name__ == "__main__":
    main()
