"""IMU calibration on the real imucal session and on the virtual IMU, beside imucal.

    python benchmarks/bench_calibration.py

Real data (../shared/data/imucal, MIT): imucal's own Ferraris calibration with its section
list, twr's six-face fit with the same list, and twr's without it (sections found in the
data).  Each result is judged the same way, on what none of them fitted: the |g| error of
every still period the detector finds (not only the six faces), and the angle between
the gravity direction measured after each motion and the one carried there by integrating
the calibrated gyroscope (bias from the still periods).  Virtual IMU: twr's multi-position
fit on hand-turned sessions against the true error model, several seeds.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from twr.calibrate import ferraris, multipos  # noqa: E402
from twr.models.imu import accel_si_per_count, gyro_si_per_count  # noqa: E402
from twr.calibrate.static import detect  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "imucal"
G = 9.80665


def judge(t, acc_c, gyr_c):
    ivs = detect(t, acc_c, 5.0)
    means = np.array([acc_c[iv.start:iv.stop].mean(axis=0) for iv in ivs])
    g_err = np.linalg.norm(means, axis=1) - G
    bias = multipos.gyro_bias_track(t, gyr_c, ivs)
    segs = [(a.stop - 1, b.start) for a, b in zip(ivs, ivs[1:])]
    dirs = multipos.propagate(t, gyr_c - bias, segs, means[:-1])
    ang = multipos.angle_deg(dirs, means[1:])
    return len(ivs), float(np.sqrt(np.mean(g_err ** 2))), float(np.sqrt(np.mean(ang ** 2)))


def real() -> None:
    import pandas as pd
    from imucal import FerrarisCalibration, ferraris_regions_from_section_list

    df = pd.read_csv(DATA / "example_ferraris_session.csv", index_col=0)
    fs = 102.4
    t = np.arange(len(df)) / fs
    acc = df[["acc_x", "acc_y", "acc_z"]].to_numpy()
    gyr_deg = df[["gyr_x", "gyr_y", "gyr_z"]].to_numpy()
    gyr = np.radians(gyr_deg)
    doc = json.loads((DATA / "example_ferraris_session_list.json").read_text())
    sections = pd.DataFrame.from_dict(doc, orient="index")
    rows = [("uncalibrated", 0.0, acc, gyr)]
    t0 = time.perf_counter()
    info = FerrarisCalibration().compute(ferraris_regions_from_section_list(df, sections), fs,
                                         from_acc_unit="m/s^2", from_gyr_unit="deg/s")
    dt = time.perf_counter() - t0
    a_c, g_c = info.calibrate(acc, gyr_deg, "m/s^2", "deg/s")
    rows.append(("imucal Ferraris, section list", dt, a_c, np.radians(g_c)))
    listed = {k: (v["start"], v["end"]) for k, v in doc.items()}
    for label, sec in (("twr ferraris, section list", listed), ("twr ferraris, sections found", None)):
        t0 = time.perf_counter()
        cal = ferraris.calibrate(t, acc, gyr, sections=sec)
        dt = time.perf_counter() - t0
        a_c, g_c = cal.apply(acc, gyr)
        rows.append((label, dt, a_c, g_c))
    print("real imucal session (6 faces + 3 turns, 102.4 Hz): judged on every still period found")
    print(f"{'calibration':34s}{'still periods':>14s}{'|g| err RMS m/s²':>18s}{'gravity dir RMS °':>19s}{'fit s':>8s}")
    for label, dt, a_c, g_c in rows:
        n, ge, de = judge(t, a_c, g_c)
        print(f"{label:34s}{n:14d}{ge:18.4f}{de:19.3f}{dt:8.3f}")


def virtual(seeds=(0, 1, 2, 3, 4)) -> None:
    from imu_sessions import session

    print("\nvirtual MPU9250, hand-turned sessions (19 poses), twr multi-position vs the true model")
    print(f"{'seed':>4s}{'acc scale err %':>17s}{'acc mis err °':>15s}{'gyro scale err %':>18s}"
          f"{'gyro mis err °':>16s}{'fit s':>8s}")
    for seed in seeds:
        t, ac, gc, true = session(seed)
        ka, kg = accel_si_per_count(true.accel_fs_g), gyro_si_per_count(true.gyro_fs_dps)
        t0 = time.perf_counter()
        cal = multipos.calibrate(t, ac * ka, gc * kg)
        dt = time.perf_counter() - t0
        sa = np.abs(np.array(cal.accel.scale) * ka / np.array(true.accel.scale) - 1).max() * 100
        sg = np.abs(np.array(cal.gyro.scale) * kg / np.array(true.gyro.scale) - 1).max() * 100
        ma = np.degrees(np.abs(np.subtract(cal.accel.misalignment, true.accel.misalignment))).max()
        mg = np.degrees(np.abs(np.subtract(cal.gyro.misalignment, true.gyro.misalignment))).max()
        print(f"{seed:4d}{sa:17.4f}{ma:15.4f}{sg:18.4f}{mg:16.4f}{dt:8.2f}")


if __name__ == "__main__":
    if DATA.is_dir():
        real()
    else:
        print(f"{DATA} is absent: real-data table skipped")
    virtual()
