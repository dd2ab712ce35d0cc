"""Start-up time of the `twr` command beside `python -c "import serial"` (issue #11).

    python benchmarks/bench_startup.py [--runs 15]

Each row is the median wall time of a fresh process (run from this folder, so the
checkout's own `twr/` cannot shadow the installed package) and which of the scientific
stack it imported.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
HEAVY = ("numpy", "scipy", "numba", "matplotlib", "mcap", "rich")
PROBE = ("import sys, runpy; sys.argv = ['twr'] + sys.argv[1:]\n"
         "try:\n    runpy.run_module('twr', run_name='__main__')\n"
         "except SystemExit:\n    pass\n"
         "print(' '.join(sorted({m.split('.')[0] for m in sys.modules} & set(%r))), file=sys.stderr)" % (HEAVY,))


def wall(cmd: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=HERE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def heavy(args: list[str]) -> str:
    r = subprocess.run([sys.executable, "-c", PROBE, *args], cwd=HERE, capture_output=True, text=True)
    return r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=15)
    runs = ap.parse_args().runs
    twr = shutil.which("twr") or str(Path(sys.executable).with_name("twr"))
    rows = [("python -c 'import serial' (peer)", [sys.executable, "-c", "import serial"], None),
            ("python -c pass", [sys.executable, "-c", "pass"], None),
            ("twr --help", [twr, "--help"], ["--help"]),
            ("twr ports", [twr, "ports"], ["ports"]),
            ("twr log --help", [twr, "log", "--help"], ["log", "--help"]),
            ("twr calibrate --help", [twr, "calibrate", "--help"], ["calibrate", "--help"])]
    peer = None
    print(f"| command | median wall [ms] | vs import serial | imports of {', '.join(HEAVY)} |")
    print("|---|---:|---:|---|")
    for name, cmd, args in rows:
        t = wall(cmd, runs)
        peer = peer or t
        print(f"| `{name}` | {t * 1e3:.0f} | {t / peer:.2f}× | {heavy(args) if args else '–'} |")
    print(json.dumps({"python": sys.version.split()[0], "runs": runs}))


if __name__ == "__main__":
    main()
