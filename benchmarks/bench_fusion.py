"""Mahony fusion on the BROAD trials: accuracy and speed beside ahrs, imufusion and vqf.

    python benchmarks/bench_fusion.py [--broad ../shared/data/broad]

Accuracy: inclination RMSE [deg] over each trial's movement samples (6D: gyroscope and
accelerometer only), the BROAD metric.  Rows: twr's Mahony with its defaults; twr's plain
filter with BROAD's published Mahony gains (kp 0.74, ki 0.0012); ahrs' Mahony with the
same gains and initial state; imufusion's AHRS with its defaults (gain 0.5, NWU).
Speed: samples/s over one trial: twr batch (numba if installed, and the pure-Python loop),
ahrs' Mahony, imufusion called sample by sample from Python, and vqf's offline batch call.
BROAD: Laidig, Caruso, Cereatti & Seel, Data 6(7) 2021, CC BY 4.0.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

import twr.calibrate.mahony as mahony  # noqa: E402
from twr.calibrate import Mahony, broad  # noqa: E402


def ahrs_mahony(t, q0):
    from ahrs.filters import Mahony as AM

    return AM(gyr=t.gyr, acc=t.acc, frequency=t.sample_rate, k_P=0.74, k_I=0.0012, q0=q0).Q


def imufusion_loop(t):
    import imufusion

    a = imufusion.Ahrs()
    s = imufusion.AhrsSettings()
    s.sample_rate = int(round(t.sample_rate))
    a.set_settings(s) if hasattr(a, "set_settings") else None
    a.set_sample_period(1.0 / t.sample_rate)
    gd = np.degrees(t.gyr)
    ag = t.acc / 9.80665
    out = np.empty((len(gd), 4))
    for i in range(len(gd)):
        a.update_no_magnetometer(gd[i], ag[i])
        out[i] = a.get_quaternion()
    return out


def vqf_offline(t):
    from vqf import offlineVQF

    return offlineVQF(np.ascontiguousarray(t.gyr), np.ascontiguousarray(t.acc), None,
                      1.0 / t.sample_rate)["quat6D"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--broad", type=Path, default=ROOT.parent / "shared" / "data" / "broad")
    args = ap.parse_args()
    paths = broad.trials(args.broad)
    if not paths:
        sys.exit(f"no BROAD trials in {args.broad}")
    trials = [broad.load(p) for p in paths]
    cols = ("twr default", "twr plain", "ahrs Mahony", "imufusion", "vqf")
    print(f"{'trial':42s}" + "".join(f"{c:>13s}" for c in cols))
    table = []
    for t in trials:
        ours = Mahony(sample_rate=t.sample_rate).run(t.gyr, t.acc)
        plain = Mahony.plain(0.74, 0.0012, t.sample_rate).run(t.gyr, t.acc)
        row = [broad.inclination_rmse_deg(ours, t), broad.inclination_rmse_deg(plain, t)]
        qa = ahrs_mahony(t, plain[0])
        row.append(broad.inclination_rmse_deg(qa, t))
        row.append(broad.inclination_rmse_deg(imufusion_loop(t), t))
        row.append(broad.inclination_rmse_deg(vqf_offline(t), t))
        table.append(row)
        print(f"{t.name[:42]:42s}" + "".join(f"{v:13.2f}" for v in row))
    mean = np.mean(table, axis=0)
    print(f"{'mean':42s}" + "".join(f"{v:13.2f}" for v in mean))

    t = trials[0]
    n = len(t.gyr)
    Mahony().run(t.gyr[:10], t.acc[:10])  # compile once (numba) before timing

    def rate(fn, repeat=3):
        best = min(_time(fn) for _ in range(repeat))
        return n / best

    rows = [(f"twr Mahony.run ({mahony.BACKEND})", rate(lambda: Mahony(sample_rate=t.sample_rate).run(t.gyr, t.acc)))]
    compiled = mahony._run
    mahony._run = mahony._run_python
    rows.append(("twr Mahony.run (pure Python)", rate(lambda: Mahony(sample_rate=t.sample_rate).run(t.gyr, t.acc))))
    mahony._run = compiled
    rows.append(("ahrs Mahony (batch)", rate(lambda: ahrs_mahony(t, None), 1)))
    rows.append(("imufusion, per-sample loop", rate(lambda: imufusion_loop(t))))
    rows.append(("vqf offlineVQF (batch)", rate(lambda: vqf_offline(t))))
    ref = rows[2][1]
    print(f"\n{'speed, one trial of ' + str(n) + ' samples':42s}{'samples/s':>14s}{'vs ahrs':>10s}")
    for name, r in rows:
        print(f"{name:42s}{r:14,.0f}{r / ref:9.1f}x")


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
