"""The MPU9250 of Appendix B and its sensor error model.

The datasheet's figures (PS-MPU-9250A-01, Table B.2 of the thesis): the sensitivities of
each full-scale range, the tolerances and noise densities.

The error model, per triad (imu_tk's convention, Tedaldi, Pretto & Menegatti, ICRA 2014)::

    calibrated = T · K · (raw − b)

``K`` diagonal scale, ``T`` misalignment / non-orthogonality, ``b`` bias.  The
accelerometer's ``T`` is upper triangular (3 angles: it *defines* the body frame, x along
the accelerometer's x axis, y in its x-y plane); the gyroscope's ``T`` has 6 angles and
maps the gyroscope into that same accelerometer frame.

``raw`` is the sensor reading in nominal SI units (m/s², rad/s: counts times the
datasheet sensitivity of the configured full-scale range), so a perfect sensor has
``K = I``, ``T = I``, ``b = 0``; :meth:`TriadCalibration.for_counts` gives the same model
for raw counts, as the firmware applies it.  :class:`ImuErrorModel` is a whole sensor
(both triads, on raw counts), nominal or drawn within the datasheet's tolerances.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


from .constants import G

GYRO_LSB_PER_DPS = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}
ACCEL_LSB_PER_G = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}


def accel_si_per_count(fs_g: int) -> float:
    """m/s² per count at the ±``fs_g`` g range."""
    return G / ACCEL_LSB_PER_G[fs_g]


def gyro_si_per_count(fs_dps: int) -> float:
    """rad/s per count at the ±``fs_dps`` °/s range."""
    return math.radians(1.0) / GYRO_LSB_PER_DPS[fs_dps]


# datasheet figures
GYRO_NOISE_DPS_RTHZ = 0.01       # rate noise spectral density
ACCEL_NOISE_UG_RTHZ = 300.0      # accelerometer noise density
SCALE_TOL = 0.03                 # sensitivity scale factor tolerance, ±3 %
CROSS_AXIS = 0.02                # cross-axis sensitivity, ±2 %
GYRO_OFFSET_DPS = 5.0            # zero-rate output tolerance, ±5 °/s
ACCEL_OFFSET_MG = 80.0           # zero-g output tolerance, ±80 mg
BANDWIDTH_HZ = 92.0              # DLPF setting used by both firmwares


MODEL = "imu_tk: calibrated = T K (raw - b); raw in nominal SI units; gyro in the accelerometer frame"
ACCEL_ANGLES = ("yz", "zy", "zx")
GYRO_ANGLES = ("yz", "zy", "xz", "zx", "xy", "yx")


def accel_T(yz: float, zy: float, zx: float) -> np.ndarray:
    return np.array([[1.0, -yz, zy], [0.0, 1.0, -zx], [0.0, 0.0, 1.0]])


def gyro_T(yz: float, zy: float, xz: float, zx: float, xy: float, yx: float) -> np.ndarray:
    return np.array([[1.0, -yz, zy], [xz, 1.0, -zx], [-xy, yx, 1.0]])


@dataclass(frozen=True)
class TriadCalibration:
    """One triad: ``scale`` (3) [output unit per raw unit], ``misalignment`` angles [rad]
    (3 or 6, imu_tk order), ``bias`` (3) in the raw unit; ``std`` the 1-σ uncertainty of
    each, same layout.  The simulator's true sensor errors use it too, on raw counts."""

    scale: tuple
    misalignment: tuple
    bias: tuple
    unit: str  # SI unit of the calibrated output: "m/s^2" or "rad/s"
    std: dict = field(default_factory=dict)
    raw_unit: str = ""  # unit of raw and bias: "" = nominal SI (``unit``), or "count"

    @cached_property
    def T(self) -> np.ndarray:
        m = self.misalignment
        return accel_T(*m) if len(m) == 3 else gyro_T(*m)

    @cached_property
    def TK(self) -> np.ndarray:
        return self.T @ np.diag(self.scale)

    def apply(self, raw: np.ndarray) -> np.ndarray:
        """Calibrated (…, 3) from raw (…, 3) in nominal SI units."""
        return (np.asarray(raw, float) - np.asarray(self.bias)) @ self.TK.T

    @staticmethod
    def identity(n_angles: int, unit: str) -> "TriadCalibration":
        return TriadCalibration((1.0, 1.0, 1.0), (0.0,) * n_angles, (0.0, 0.0, 0.0), unit)

    def for_counts(self, si_per_count: float) -> "TriadCalibration":
        """The same model on raw counts: scale [SI/count], bias [count]."""
        return TriadCalibration(tuple(k * si_per_count for k in self.scale), self.misalignment,
                                tuple(b / si_per_count for b in self.bias), self.unit,
                                raw_unit="count")

    def to_dict(self) -> dict:
        names = ACCEL_ANGLES if len(self.misalignment) == 3 else GYRO_ANGLES
        return {"scale": list(self.scale),
                "misalignment_rad": dict(zip(names, self.misalignment)),
                "bias": list(self.bias), "bias_unit": self.raw_unit or self.unit, "std": self.std}

    @staticmethod
    def from_dict(d: dict, unit: str, where: str = "", angles: tuple = ()) -> "TriadCalibration":
        """The triad of a calibration file's ``accel`` or ``gyro`` object, checked field by
        field: raises ``ValueError`` naming the first bad one (``where`` prefixes it)."""
        if not isinstance(d, dict):
            raise ValueError(f"{where} must be an object with scale, misalignment_rad and bias")
        names = angles or (ACCEL_ANGLES if len(d.get("misalignment_rad") or ()) == 3 else GYRO_ANGLES)
        scale = _numbers(d, "scale", 3, where, nonzero=True)
        bias = _numbers(d, "bias", 3, where)
        mis = d.get("misalignment_rad")
        if not isinstance(mis, dict) or set(mis) != set(names):
            raise ValueError(f"{where}.misalignment_rad must be an object with the angles "
                             f"{', '.join(names)} [rad]")
        angles_v = _numbers({"m": [mis[n] for n in names]}, "m", len(names), f"{where}.misalignment_rad")
        if max(abs(a) for a in angles_v) > 0.5:
            raise ValueError(f"{where}.misalignment_rad holds {max(angles_v, key=abs):g} rad; "
                             "misalignment angles are small (radians, not degrees)")
        std = d.get("std", {})
        if not isinstance(std, dict):
            raise ValueError(f"{where}.std must be an object")
        return TriadCalibration(scale, angles_v, bias, unit, std)


@dataclass(frozen=True)
class ImuErrorModel:
    accel: TriadCalibration  # on raw counts: scale [m/s² per count], bias [count]
    gyro: TriadCalibration   # on raw counts: scale [rad/s per count], bias [count]
    gyro_fs_dps: int = 500
    accel_fs_g: int = 4

    @staticmethod
    def nominal(gyro_fs_dps: int = 500, accel_fs_g: int = 4) -> "ImuErrorModel":
        ka = G / ACCEL_LSB_PER_G[accel_fs_g]
        kg = math.radians(1.0) / GYRO_LSB_PER_DPS[gyro_fs_dps]
        return ImuErrorModel(TriadCalibration((ka,) * 3, (0.0,) * 3, (0.0,) * 3, "m/s^2", raw_unit="count"),
                             TriadCalibration((kg,) * 3, (0.0,) * 6, (0.0,) * 3, "rad/s", raw_unit="count"),
                             gyro_fs_dps, accel_fs_g)

    @staticmethod
    def draw(rng: np.random.Generator, gyro_fs_dps: int = 500, accel_fs_g: int = 4) -> "ImuErrorModel":
        """A sensor drawn uniformly within the datasheet tolerances."""
        ka = G / ACCEL_LSB_PER_G[accel_fs_g]
        kg = math.radians(1.0) / GYRO_LSB_PER_DPS[gyro_fs_dps]

        def u(lim, n):
            return tuple(float(x) for x in rng.uniform(-lim, lim, n))

        a_bias = tuple(x * ACCEL_LSB_PER_G[accel_fs_g] / 1000.0 for x in u(ACCEL_OFFSET_MG, 3))
        g_bias = tuple(x * GYRO_LSB_PER_DPS[gyro_fs_dps] for x in u(GYRO_OFFSET_DPS, 3))
        accel = TriadCalibration(tuple(ka * (1 + e) for e in u(SCALE_TOL, 3)), u(CROSS_AXIS, 3), a_bias,
                                 "m/s^2", raw_unit="count")
        gyro = TriadCalibration(tuple(kg * (1 + e) for e in u(SCALE_TOL, 3)), u(CROSS_AXIS, 6), g_bias,
                                "rad/s", raw_unit="count")
        return ImuErrorModel(accel, gyro, gyro_fs_dps, accel_fs_g)

    def as_dict(self) -> dict:
        return {"accel": self.accel.to_dict(), "gyro": self.gyro.to_dict(),
                "gyro_fs_dps": self.gyro_fs_dps, "accel_fs_g": self.accel_fs_g,
                "model": "x = T K (raw - b); K [SI/count], T imu_tk misalignment [rad], b [count]"}


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(d: dict, key: str, n: int, where: str, nonzero: bool = False) -> tuple:
    v = d.get(key)
    if not isinstance(v, list) or len(v) != n or not all(_finite(x) for x in v) \
            or (nonzero and any(x == 0 for x in v)):
        what = f"{n} finite{', non-zero' if nonzero else ''} numbers"
        raise ValueError(f"{where}.{key} must be {what} (got {json.dumps(v)[:60]})")
    return tuple(float(x) for x in v)


def _plain(x):
    """JSON-safe: numpy scalars and arrays to Python, NaN to None."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return None if not math.isfinite(v) else v
    if isinstance(x, np.integer):
        return int(x)
    return x

