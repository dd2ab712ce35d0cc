"""Multi-position calibration without a fixture (Tedaldi, Pretto & Menegatti, ICRA 2014).

1. Static intervals are found in the data (:mod:`calibrate.static`).
2. Accelerometer: the 9 parameters (3 angles, 3 scales, 3 biases) that make the mean of
   every static interval read |g| (``scipy.optimize.least_squares``).
3. Gyroscope bias: the static intervals' mean rate, interpolated in time between them
   (the bias wanders).  Gyroscope scale and misalignment (6 angles, 3 scales): integrating
   the calibrated rate through each motion between two static intervals must carry the
   gravity direction measured in the first into the one measured in the second.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from twr.common.errors import UserError

from twr.models.imu import TriadCalibration, accel_T, gyro_T

from .model import ImuCalibration
from .static import Interval, distinct_directions, sweep_thresholds

from twr.models.constants import G
MIN_INTERVALS = 9           # the accelerometer model has 9 parameters
WARN_INTERVALS = 12
MIN_DIRECTIONS = 9          # fewer distinct poses cannot determine the model
EXCITATION_MIN_EIG = 0.08   # of the gravity directions' second moment (1/3 when uniform)



class TooFewPoses(UserError):
    """The session holds fewer distinct orientations than the multi-position fit needs
    (``twr calibrate imu --method auto`` then falls back to Ferraris' protocol)."""


def check_inputs(t: np.ndarray, acc: np.ndarray, gyr: np.ndarray, gravity: float) -> None:
    if len(t) < 100:
        raise UserError(f"only {len(t)} samples; a calibration needs a recording of minutes")
    for name, x in (("t", t), ("acc", acc), ("gyr", gyr)):
        bad = ~np.isfinite(x)
        if bad.any():
            raise UserError(f"{bad.any(axis=-1).sum() if x.ndim > 1 else bad.sum()} samples of {name} "
                            "are NaN or infinite; clean the recording (or cut the damaged part)")
    if np.any(np.diff(t) <= 0):
        raise UserError("time does not increase monotonically; check the t column (seconds)")
    norm = float(np.median(np.linalg.norm(acc, axis=1)))
    if not 0.5 * gravity < norm < 2.0 * gravity:
        raise UserError(f"the accelerometer's median |a| is {norm:.4g} in SI units, not about "
                        f"{gravity:.2f} m/s²: check --accel-unit (m/s2, g or counts with --accel-fs)")


def fit_accel(means: np.ndarray, gravity: float) -> tuple[TriadCalibration, np.ndarray]:
    """Accelerometer model from (M, 3) static means; returns it and the residuals [m/s²]."""
    def residual(p):
        return np.linalg.norm((means - p[6:9]) @ (accel_T(*p[:3]) @ np.diag(p[3:6])).T, axis=1) - gravity

    p0 = np.array([0, 0, 0, 1, 1, 1, 0, 0, 0], float)
    sol = least_squares(residual, p0, method="lm", x_scale=[1e-2] * 3 + [1e-2] * 3 + [0.1] * 3)
    std = _std(sol, len(means))
    cal = TriadCalibration(tuple(sol.x[3:6]), tuple(sol.x[:3]), tuple(sol.x[6:9]), "m/s^2",
                           {"misalignment_rad": std[:3].tolist(), "scale": std[3:6].tolist(),
                            "bias": std[6:9].tolist()})
    return cal, sol.fun


def _std(sol, n_obs: int) -> np.ndarray:
    """1-σ of the parameters from the Jacobian, scaled by the residual variance."""
    dof = max(1, n_obs - len(sol.x))
    s2 = float(sol.fun @ sol.fun) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        return np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:
        return np.full(len(sol.x), np.nan)


def gyro_bias_track(t: np.ndarray, gyr: np.ndarray, intervals: list[Interval]) -> np.ndarray:
    """(N, 3) bias: the static means, linearly interpolated in time (held at the ends)."""
    tc = np.array([t[iv.start:iv.stop].mean() for iv in intervals])
    mc = np.array([gyr[iv.start:iv.stop].mean(axis=0) for iv in intervals])
    return np.column_stack([np.interp(t, tc, mc[:, k]) for k in range(3)])


def propagate(t: np.ndarray, omega: np.ndarray, segments: list[tuple[int, int]],
              g0: np.ndarray) -> np.ndarray:
    """Gravity direction after each motion: (S, 3) unit vectors in the sensor frame.

    ``omega`` (N, 3) calibrated rate [rad/s]; a segment (a, b) runs from sample a to b;
    ``g0`` (S, 3) the directions at the start.  The body turns by ω·dt per step (trapezoid
    rate, exact rotation), so a vector fixed in the earth frame turns by −ω·dt in the
    sensor frame.  All segments advance together (padded), one numpy step per sample.
    """
    lengths = np.array([b - a for a, b in segments])
    steps = int(lengths.max())
    S = len(segments)
    rot = np.zeros((S, steps, 3))
    for j, (a, b) in enumerate(segments):
        w = 0.5 * (omega[a:b] + omega[a + 1:b + 1])
        rot[j, :b - a] = w * np.diff(t[a:b + 1])[:, None]
    g = g0 / np.linalg.norm(g0, axis=1, keepdims=True)
    for k in range(steps):
        r = -rot[:, k]
        th = np.linalg.norm(r, axis=1)
        moving = th > 0
        if not moving.any():
            continue
        u = np.zeros_like(r)
        u[moving] = r[moving] / th[moving, None]
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        g = g * c + np.cross(u, g) * s + u * (u * g).sum(axis=1, keepdims=True) * (1 - c)
    return g


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), (a * b).sum(axis=1)))


def fit_gyro(t, gyr, bias_track, segments, g_start, g_end) -> tuple[TriadCalibration, np.ndarray]:
    """Gyroscope scale and misalignment that carry each motion's start direction ``g_start``
    (S, 3) into its end direction ``g_end`` (S, 3); both are directions, any length.  The
    residuals are differences of unit vectors (≈ radians), so the covariance is too."""
    u_end = g_end / np.linalg.norm(g_end, axis=1, keepdims=True)

    def residual(p):
        omega = (gyr - bias_track) @ (gyro_T(*p[:6]) @ np.diag(p[6:9])).T
        return (propagate(t, omega, segments, g_start) - u_end).ravel()

    p0 = np.array([0.0] * 6 + [1.0] * 3)
    sol = least_squares(residual, p0, method="trf", x_scale=[1e-2] * 9)
    std = _std(sol, 2 * len(segments))  # two degrees of freedom per direction
    bias = bias_track.mean(axis=0)
    cal = TriadCalibration(tuple(sol.x[6:9]), tuple(sol.x[:6]), tuple(bias), "rad/s",
                           {"misalignment_rad": std[:6].tolist(), "scale": std[6:9].tolist()})
    return cal, sol.fun


def calibrate(t: np.ndarray, acc: np.ndarray, gyr: np.ndarray, gravity: float = G,
              progress: Callable[[str], None] = lambda s: None) -> ImuCalibration:
    """Calibrate from a hand-turned session: ``t`` (N,) s, ``acc`` (N, 3) m/s² and ``gyr``
    (N, 3) rad/s, both in nominal units, sensor frame."""
    check_inputs(t, acc, gyr, gravity)
    progress("finding static intervals")
    best = None
    for k, intervals in sweep_thresholds(t, acc, gyr=gyr):
        if len(intervals) < MIN_INTERVALS:
            continue
        means = np.array([acc[iv.start:iv.stop].mean(axis=0) for iv in intervals])
        if distinct_directions(means) < MIN_DIRECTIONS:
            continue
        cal, res = fit_accel(means, gravity)
        score = float(np.sqrt(np.mean(res ** 2)))
        if best is None or score < best[0]:
            best = (score, k, intervals, means, cal, res)
    if best is None:
        _refuse(t, acc)
    score, k, intervals, means, acc_cal, acc_res = best
    warnings = []
    if len(intervals) < WARN_INTERVALS:
        warnings.append(f"only {len(intervals)} static intervals: imu_tk recommends 20 or more "
                        "poses for a well-conditioned fit")
    u = means / np.linalg.norm(means, axis=1, keepdims=True)
    eig = float(np.linalg.eigvalsh(u.T @ u / len(u)).min())
    if eig < EXCITATION_MIN_EIG:
        warnings.append(f"the poses do not excite all axes (smallest eigenvalue of the gravity "
                        f"directions' spread {eig:.3f}, uniform is 0.333): add poses with that "
                        "axis up and down")
    fs = (len(t) - 1) / (t[-1] - t[0])
    short = [iv for iv in intervals if len(iv) < 2.5 * fs]
    if short:
        warnings.append(f"{len(short)} static intervals are shorter than 2.5 s; hold each pose longer")

    progress(f"accelerometer fitted on {len(intervals)} poses; fitting the gyroscope")
    bias_track = gyro_bias_track(t, gyr, intervals)
    segments = [(a.stop - 1, b.start) for a, b in zip(intervals, intervals[1:])]
    g_start, g_end = acc_cal.apply(means[:-1]), acc_cal.apply(means[1:])
    gyro_cal, _ = fit_gyro(t, gyr, bias_track, segments, g_start, g_end)

    # evidence: the same quantities before (nominal sensor) and after
    before_g = np.linalg.norm(means, axis=1) - gravity
    raw_dirs = propagate(t, gyr, segments, means[:-1])
    omega = (gyr - bias_track) @ gyro_cal.TK.T
    cal_dirs = propagate(t, omega, segments, g_start)
    quality = {
        "static_intervals": [{"start_s": float(t[iv.start] - t[0]), "stop_s": float(t[iv.stop - 1] - t[0]),
                              "g_error_before_mps2": float(b), "g_error_after_mps2": float(a)}
                             for iv, b, a in zip(intervals, before_g, acc_res)],
        "g_error_rms_before_mps2": float(np.sqrt(np.mean(before_g ** 2))),
        "g_error_rms_after_mps2": score,
        "motions": [{"from_s": float(t[a] - t[0]), "to_s": float(t[b] - t[0]),
                     "gravity_direction_error_before_deg": float(eb),
                     "gravity_direction_error_after_deg": float(ea)}
                    for (a, b), eb, ea in zip(segments, angle_deg(raw_dirs, means[1:]),
                                              angle_deg(cal_dirs, g_end))],
        "threshold_multiple": k,
        "excitation_min_eigenvalue": eig,
    }
    mot = quality["motions"]
    quality["gravity_direction_rms_before_deg"] = float(np.sqrt(np.mean(
        [m["gravity_direction_error_before_deg"] ** 2 for m in mot])))
    quality["gravity_direction_rms_after_deg"] = float(np.sqrt(np.mean(
        [m["gravity_direction_error_after_deg"] ** 2 for m in mot])))
    return ImuCalibration(acc_cal, gyro_cal, "multi-position (Tedaldi et al. 2014)", gravity,
                          quality, tuple(warnings))


def _refuse(t: np.ndarray, acc: np.ndarray) -> None:
    ivs = max((ivs for _, ivs in sweep_thresholds(t, acc)), key=len)
    n = len(ivs)
    if n == 0:
        raise UserError("no static interval found: hold the IMU still for a few seconds in each pose")
    means = np.array([acc[iv.start:iv.stop].mean(axis=0) for iv in ivs])
    d = distinct_directions(means)
    if d <= 1:
        raise UserError(f"all {n} static intervals are in one orientation: turn the IMU to "
                        f"at least {MIN_DIRECTIONS} different poses (faces and tilts)")
    raise TooFewPoses(f"{n} static intervals in {d} distinct orientations; the model needs at least "
                    f"{MIN_DIRECTIONS} (or the six faces and three turns of --method ferraris)")
