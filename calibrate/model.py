"""The IMU calibration result (``CALIB.json``): both triads of the sensor error model
(:mod:`twr.models.imu`), the gravity and the noise it was fitted with, and its loader.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.common.errors import UserError
from twr.common.files import read_json
from twr.models.imu import ACCEL_ANGLES, GYRO_ANGLES, MODEL, TriadCalibration, _finite, _plain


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
        doc = read_json(path, "the CALIB.json of `twr calibrate imu`", "a calibration file")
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


