"""The IMU sensor error model and its JSON form.

Per triad (imu_tk's convention, Tedaldi, Pretto & Menegatti, ICRA 2014)::

    calibrated = T · K · (raw − b)

``K`` diagonal scale, ``T`` misalignment / non-orthogonality, ``b`` bias.  The
accelerometer's ``T`` is upper triangular (3 angles: it *defines* the body frame, x along
the accelerometer's x axis, y in its x-y plane); the gyroscope's ``T`` has 6 angles and
maps the gyroscope into that same accelerometer frame.

``raw`` is the sensor reading in nominal SI units (m/s², rad/s: counts times the
datasheet sensitivity of the configured full-scale range), so a perfect sensor has
``K = I``, ``T = I``, ``b = 0``; :meth:`TriadCalibration.for_counts` gives the same model
for raw counts, as the firmware applies it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from link.errors import UserError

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
                                tuple(b / si_per_count for b in self.bias), self.unit)

    def to_dict(self) -> dict:
        names = ACCEL_ANGLES if len(self.misalignment) == 3 else GYRO_ANGLES
        return {"scale": list(self.scale),
                "misalignment_rad": dict(zip(names, self.misalignment)),
                "bias": list(self.bias), "bias_unit": self.unit, "std": self.std}

    @staticmethod
    def from_dict(d: dict, unit: str) -> "TriadCalibration":
        names = ACCEL_ANGLES if len(d["misalignment_rad"]) == 3 else GYRO_ANGLES
        return TriadCalibration(tuple(d["scale"]), tuple(d["misalignment_rad"][n] for n in names),
                                tuple(d["bias"]), unit, d.get("std", {}))


@dataclass(frozen=True)
class ImuCalibration:
    """Both triads, how they were obtained and how good they are."""

    accel: TriadCalibration
    gyro: TriadCalibration
    method: str
    gravity_mps2: float
    quality: dict = field(default_factory=dict)
    warnings: tuple = ()
    noise: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)

    def apply(self, acc: np.ndarray, gyr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(acc [m/s²], gyr [rad/s]) calibrated, from (N, 3) raw in nominal SI units."""
        return self.accel.apply(acc), self.gyro.apply(gyr)

    def to_json(self) -> str:
        doc = {"model": MODEL, "method": self.method, "gravity_mps2": self.gravity_mps2,
               "accel": self.accel.to_dict(), "gyro": self.gyro.to_dict(),
               "quality": self.quality, "warnings": list(self.warnings), "noise": self.noise,
               "source": self.source}
        return json.dumps(_plain(doc), indent=1)

    @staticmethod
    def load(path: Path) -> "ImuCalibration":
        try:
            doc = json.loads(Path(path).read_text())
            if not str(doc.get("model", "")).startswith("imu_tk"):
                raise UserError(f"{path}: not a twr IMU calibration (no imu_tk model line); "
                                "make one with `twr calibrate imu`")
            return ImuCalibration(
                TriadCalibration.from_dict(doc["accel"], "m/s^2"),
                TriadCalibration.from_dict(doc["gyro"], "rad/s"),
                doc["method"], float(doc["gravity_mps2"]), doc.get("quality", {}),
                tuple(doc.get("warnings", ())), doc.get("noise", {}), doc.get("source", {}))
        except FileNotFoundError:
            raise UserError(f"{path}: no such calibration file") from None
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
            raise UserError(f"{path}: not a valid calibration file ({type(e).__name__}: {e})") from None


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


__all__ = ["ImuCalibration", "TriadCalibration", "accel_T", "gyro_T"]
