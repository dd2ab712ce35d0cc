"""Hand-turned calibration sessions recorded from the virtual IMU, with their ground truth."""

from functools import lru_cache

import numpy as np
from twr.models.imu import accel_si_per_count, gyro_si_per_count
from twr.sim_devices.ports import make_link

from twr import link


@lru_cache(maxsize=None)
def session(seed: int, kind: str = "twip", poses: int = 18):
    """(t s, acc_counts (N,3), gyr_counts (N,3), error model) of one calibration programme
    (``poses`` turned through after the initial still period)."""
    lk = make_link(kind, {"seed": str(seed), "poses": str(poses)})
    lk.device.receive(link.encode("set_mode", {"mode": "calibrate"}))
    dec, rows = link.Decoder(), []
    while not lk.device.calibration_over or not rows:
        lk.run(0.5, bounded=False)
        for m in dec.feed(lk.take()):
            if m.name == "imu_raw":
                f = m.fields
                rows.append((m.t_us / 1e6, f["ax"], f["ay"], f["az"], f["gx"], f["gy"], f["gz"]))
    a = np.array(rows, float)
    return a[:, 0], a[:, 1:4], a[:, 4:7], lk.device.imu_model


def nominal_si(seed: int, poses: int = 18):
    t, ac, gc, model = session(seed, poses=poses)
    return (t, ac * accel_si_per_count(model.accel_fs_g), gc * gyro_si_per_count(model.gyro_fs_dps),
            model)


@lru_cache(maxsize=None)
def calibrated(seed: int):
    """(multi-position calibration, true error model) of :func:`session`'s recording."""
    from twr.calibrate import multipos

    t, acc, gyr, model = nominal_si(seed)
    return multipos.calibrate(t, acc, gyr), model
