"""Static intervals: where the IMU was held still, found from the data alone.

The accelerometer's variance over a sliding window (summed over the axes) is low while
the sensor is still and high while it moves.  The threshold is a multiple of the noise
floor, itself the low percentile of that variance (at least that share of any
calibration session is still); :func:`sweep_thresholds` tries several multiples, as
imu_tk does, and the calibration keeps the one whose fit leaves the smallest residual.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NOISE_FLOOR_PERCENTILE = 10    # at least this % of a session is still
THRESHOLD_MULTIPLES = (2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
WINDOW_S = 1.0
MIN_STATIC_S = 1.0
# whatever the noise floor, a window whose variance (summed over axes) exceeds this is not
# still: (0.2 m/s²)², five times the MPU9250's noise at its widest filter setting
STILL_VARIANCE_MAX = 0.04


@dataclass(frozen=True)
class Interval:
    """Samples ``start`` … ``stop - 1``."""

    start: int
    stop: int

    def __len__(self) -> int:
        return self.stop - self.start


def moving_variance(acc: np.ndarray, window: int) -> np.ndarray:
    """Sum over axes of the centred moving variance of (N, 3) ``acc`` over ``window`` samples."""
    n = len(acc)
    window = max(2, min(window, n))
    c1 = np.vstack([np.zeros((1, 3)), np.cumsum(acc, axis=0)])
    c2 = np.vstack([np.zeros((1, 3)), np.cumsum(acc * acc, axis=0)])
    half = window // 2
    lo = np.clip(np.arange(n) - half, 0, n - window)
    hi = lo + window
    mean = (c1[hi] - c1[lo]) / window
    var = (c2[hi] - c2[lo]) / window - mean * mean
    return np.maximum(var, 0.0).sum(axis=1)


def detect(t: np.ndarray, acc: np.ndarray, multiple: float, window_s: float = WINDOW_S,
           min_static_s: float = MIN_STATIC_S, variance: np.ndarray | None = None,
           gyro_variance: np.ndarray | None = None) -> list[Interval]:
    """Static intervals of at least ``min_static_s``, each trimmed by a quarter window.
    With ``gyro_variance`` (the gyro's moving variance) a window is still only where the gyro
    is at its noise floor too: a small turn between two nearby poses barely moves the
    accelerometer's variance above its noise, but the gyro's rises by orders of magnitude."""
    fs = (len(t) - 1) / (t[-1] - t[0])
    window = max(3, int(round(window_s * fs)))
    var = moving_variance(acc, window) if variance is None else variance
    floor = np.percentile(var, NOISE_FLOOR_PERCENTILE)
    still = var <= min(multiple * max(floor, 1e-12), STILL_VARIANCE_MAX)
    if gyro_variance is not None:
        g_floor = np.percentile(gyro_variance, NOISE_FLOOR_PERCENTILE)
        still &= gyro_variance <= multiple * max(g_floor, 1e-12)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(np.int8), [0]])))
    out = []
    trim = window // 4  # the centred window already flags motion within half a window
    for a, b in zip(edges[::2], edges[1::2]):
        a, b = a + trim, b - trim
        if b - a >= min_static_s * fs:
            out.append(Interval(int(a), int(b)))
    return out


def sweep_thresholds(t: np.ndarray, acc: np.ndarray, window_s: float = WINDOW_S,
                     min_static_s: float = MIN_STATIC_S,
                     gyr: np.ndarray | None = None) -> list[tuple[float, list[Interval]]]:
    """:func:`detect` at each of the multiples (the gyro's variance too, when ``gyr`` is given)."""
    fs = (len(t) - 1) / (t[-1] - t[0])
    window = max(3, int(round(window_s * fs)))
    var = moving_variance(acc, window)
    g_var = None if gyr is None else moving_variance(gyr, window)
    return [(k, detect(t, acc, k, window_s, min_static_s, var, g_var)) for k in THRESHOLD_MULTIPLES]


def distinct_directions(means: np.ndarray, min_angle_deg: float = 10.0) -> int:
    """How many of the (M, 3) gravity directions differ by more than ``min_angle_deg``."""
    u = means / np.linalg.norm(means, axis=1, keepdims=True)
    kept: list[np.ndarray] = []
    cos = np.cos(np.radians(min_angle_deg))
    for v in u:
        if all(v @ k < cos for k in kept):
            kept.append(v)
    return len(kept)
