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

from twr.common.errors import UserError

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
        """Read and check a calibration file; every command that takes one uses this, so a
        bad file is one line naming the field, never a traceback or a NaN in firmware."""
        path = Path(path)
        try:
            doc = json.loads(path.read_text())
        except FileNotFoundError:
            raise UserError(f"{path}: no such calibration file") from None
        except IsADirectoryError:
            raise UserError(f"{path} is a folder; give the CALIB.json file") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise UserError(f"{path}: not a calibration file (not JSON: {e})") from None
        try:
            return ImuCalibration.from_document(doc)
        except ValueError as e:
            raise UserError(f"{path}: {e}; make a new one with `twr calibrate imu`") from None

    @staticmethod
    def from_document(doc) -> "ImuCalibration":
        """The calibration of a parsed JSON document; ``ValueError`` names the bad field."""
        if not isinstance(doc, dict):
            raise ValueError("not a twr IMU calibration (the file must hold one JSON object)")
        if not str(doc.get("model", "")).startswith("imu_tk"):
            raise ValueError("not a twr IMU calibration (no imu_tk model line)")
        g = doc.get("gravity_mps2")
        if not _finite(g) or not 9.0 < g < 10.5:
            raise ValueError(f"gravity_mps2 must be the local gravity in m/s² (got {g!r})")
        method = doc.get("method")
        if not isinstance(method, str):
            raise ValueError("method must be a string")
        extras = {k: doc.get(k, {}) for k in ("quality", "noise", "source")}
        for k, v in extras.items():
            if not isinstance(v, dict):
                raise ValueError(f"{k} must be an object")
        warnings = doc.get("warnings", [])
        if not isinstance(warnings, list):
            raise ValueError("warnings must be a list")
        return ImuCalibration(
            TriadCalibration.from_dict(doc.get("accel"), "m/s^2", "accel", ACCEL_ANGLES),
            TriadCalibration.from_dict(doc.get("gyro"), "rad/s", "gyro", GYRO_ANGLES),
            method, float(g), extras["quality"], tuple(warnings), extras["noise"], extras["source"])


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


__all__ = ["ImuCalibration", "TriadCalibration", "accel_T", "gyro_T"]
