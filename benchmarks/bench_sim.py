"""CPU cost of the virtual devices: device seconds simulated per CPU second.

    python benchmarks/bench_sim.py [--minutes M] [--peer PYTHON]

Runs `twr sim DEVICE --no-port --fast --capture` for M minutes of device time (default 10)
and prints CPU seconds and the speed-up over real time, beside the cost of decoding the
capture it wrote (`twr decode`, which every user runs on it).  ``--peer`` names the Python
of another install of the toolkit (say, an earlier commit's venv) whose `twr sim` runs the
same devices in the same run: its CPU seconds and the ratio are printed beside.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
from pathlib import Path


def cpu_of(cmd: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def sim(python: str, kind: str, seconds: float, cap: Path) -> float:
    return cpu_of([python, "-m", "twr", "sim", kind, "--no-port", "--fast", "--duration", str(seconds),
                   "--capture", str(cap)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--peer", help="the Python of another install of the toolkit, run beside")
    args = ap.parse_args()
    seconds = args.minutes * 60
    head = f"{'device':10} {'device s':>9} {'CPU s':>7} {'x real time':>12} {'capture MB':>11} {'decode CPU s':>13}"
    print(head + (f" {'peer CPU s':>11} {'peer x real':>12} {'speed-up':>9}" if args.peer else ""))
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("twip", "twmr", "motor-rig"):
            cap = Path(tmp) / f"{kind}.bin"
            cpu = sim(sys.executable, kind, seconds, cap)
            dec = cpu_of([sys.executable, "-m", "twr", "decode", str(cap), "--json"])
            row = f"{kind:10} {seconds:9.0f} {cpu:7.2f} {seconds / cpu:12.0f} {cap.stat().st_size / 1e6:11.2f} {dec:13.2f}"
            if args.peer:
                peer = sim(args.peer, kind, seconds, Path(tmp) / f"{kind}-peer.bin")
                row += f" {peer:11.1f} {seconds / peer:12.1f} {peer / cpu:9.1f}"
            print(row, flush=True)


if __name__ == "__main__":
    main()
