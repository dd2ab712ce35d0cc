"""CPU cost of the virtual devices: device seconds simulated per CPU second.

    python benchmarks/bench_sim.py [--minutes M]

Runs `twr sim DEVICE --no-port --fast --capture` for M minutes of device time (default 10)
and prints CPU seconds and the speed-up over real time, beside the cost of decoding the
capture it wrote (the peer every user runs on it: `twr decode`).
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    args = ap.parse_args()
    seconds = args.minutes * 60
    print(f"{'device':10} {'device s':>9} {'CPU s':>7} {'x real time':>12} {'capture MB':>11} "
          f"{'decode CPU s':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("twip", "twmr", "motor-rig"):
            cap = Path(tmp) / f"{kind}.bin"
            cpu = cpu_of([sys.executable, "-m", "twr", "sim", kind, "--no-port", "--fast",
                          "--duration", str(seconds), "--capture", str(cap)])
            dec = cpu_of([sys.executable, "-m", "twr", "decode", str(cap), "--json"])
            print(f"{kind:10} {seconds:9.0f} {cpu:7.1f} {seconds / cpu:12.1f} "
                  f"{cap.stat().st_size / 1e6:11.2f} {dec:13.2f}")


if __name__ == "__main__":
    main()
