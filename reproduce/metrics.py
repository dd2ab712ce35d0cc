"""The figures an experiment is judged by, measured from the telemetry it streamed."""

from __future__ import annotations

import numpy as np

from twr.models.constants import SUPPLY_V

from .run import Series

SETTLE_M = 0.02  # tracking error band for the twmr's settling time [m]
BALANCE_RAD = 0.05  # pitch band for the twip's settling time [rad]
SLOPE_BAND_RAD = 0.01  # band around x2_d for the slope case [rad]
X2D_RAD = 0.1368  # (6.9) for 5°, Section 6.3
ERROR_AT_S = (2.0, 5.0, 10.0)  # the twmr's tracking error is reported at these times [s]


def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """First time after which ``err`` stays within ``band``; None if it never does."""
    outside = np.nonzero(np.abs(err) > band)[0]
    if not len(outside):
        return float(t[0])
    if outside[-1] == len(err) - 1:
        return None
    return float(t[outside[-1] + 1])


def at(t: np.ndarray, y: np.ndarray, when: float) -> float | None:
    return float(np.interp(when, t, y)) if t[0] <= when <= t[-1] else None


def twmr_metrics(s: Series) -> dict:
    """The true posture's distance to the firmware's reference; the speeds it streams."""
    p, q = s["twmr_pose"], s["truth"]
    err = np.interp(p["t"], q["t"], np.hypot(q["x"] - q["x_d"], q["y"] - q["y_d"]))
    return tracking_metrics(p["t"], err, p["v"], p["v_d"])


def tracking_metrics(t: np.ndarray, err: np.ndarray, v: np.ndarray, v_d: np.ndarray) -> dict:
    """The twmr's figures from its distance to the reference ``err`` and its linear velocity."""
    v_over = float(np.max(v - v_d) / np.max(v_d))
    return {**{f"error_{w:g}s_m": at(t, err, w) for w in ERROR_AT_S},
            "settling_s": settling_time(t, err, SETTLE_M), "v_overshoot": v_over,
            "final_error_m": float(err[-1])}


def pitch_metrics(t: np.ndarray, pitch: np.ndarray, u: np.ndarray, target: float = 0.0,
                  band: float = BALANCE_RAD) -> dict:
    """An idealised pendulum's figures: settling into ``band`` of ``target``, the peak from 3 s,
    the pitch over its last second, the peak torque [N·m]."""
    after = np.abs(pitch[t >= 3.0] - target)
    return {"settling_s": settling_time(t, pitch - target, band),
            "peak_error_after_3s_rad": float(after.max()) if len(after) else None,
            "final_pitch_rad": float(pitch[t >= t[-1] - 1.0].mean()), "peak_torque_nm": float(np.abs(u).max())}


def balance_metrics(s: Series) -> dict:
    """On the true pitch (the simulated board's): the firmware's own estimate is a signal of
    the robot, not what the experiment judges."""
    st = s["truth"]
    t, pitch = st["t"], st["x3"]
    after, window = pitch[t >= 3.0], pitch[(t >= 3.0) & (t <= 10.0)]
    duty = float(np.abs(s["motor"]["duty_left"]).max())
    return {"settling_s": settling_time(t, pitch, BALANCE_RAD),
            "peak_pitch_rad": float(np.abs(pitch).max()),
            "peak_pitch_after_3s_rad": float(np.abs(after).max()) if len(after) else None,
            "rms_pitch_3_10s_rad": float(np.sqrt(np.mean(window ** 2))) if len(window) else None,
            "peak_duty": duty, "peak_pwm_v": duty * SUPPLY_V}


def slope_metrics(s: Series) -> dict:
    st = s["truth"]
    t, pitch = st["t"], st["x3"]
    last = pitch[t >= t[-1] - 1.0]
    return {"final_x2_rad": float(last.mean()), "final_x2_spread_rad": float(np.ptp(last)),
            "settling_s": settling_time(t, pitch - X2D_RAD, SLOPE_BAND_RAD),
            "peak_duty": float(np.abs(s["motor"]["duty_left"]).max())}
