"""MPU9250 gyro and accelerometer through a sensor error model (thesis Table B.2, Appendix C.2.1).

The error model is imu_tk's: a calibrated vector is ``x = T K (raw − b)`` with ``K`` the
diagonal scale [SI/count], ``T`` the misalignment (accelerometer: 3 angles, upper
triangular; gyro: 6 angles) and ``b`` the bias [count].  The simulated sensor inverts it:
``raw = (T K)⁻¹ x_true + b + noise``, quantised to int16 and saturated.  Tolerances and noise
densities are the MPU9250 datasheet's (PS-MPU-9250A-01).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from twr.calibrate.model import TriadCalibration
from twr.calibrate.mpu9250 import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS, G

# datasheet figures
GYRO_NOISE_DPS_RTHZ = 0.01       # rate noise spectral density
ACCEL_NOISE_UG_RTHZ = 300.0      # accelerometer noise density
SCALE_TOL = 0.03                 # sensitivity scale factor tolerance, ±3 %
CROSS_AXIS = 0.02                # cross-axis sensitivity, ±2 %
GYRO_OFFSET_DPS = 5.0            # zero-rate output tolerance, ±5 °/s
ACCEL_OFFSET_MG = 80.0           # zero-g output tolerance, ±80 mg
BANDWIDTH_HZ = 92.0              # DLPF setting used by both firmwares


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


class Imu:
    """Produces raw int16 counts from true body rate [rad/s] and specific force [m/s²]."""

    def __init__(self, model: ImuErrorModel, rng: np.random.Generator,
                 gyro_bias_walk_dps_rths: float = 0.002) -> None:
        self.model = model
        self.rng = rng
        self._inv_a = np.linalg.inv(model.accel.TK)
        self._inv_g = np.linalg.inv(model.gyro.TK)
        lsb_g = GYRO_LSB_PER_DPS[model.gyro_fs_dps]
        lsb_a = ACCEL_LSB_PER_G[model.accel_fs_g]
        self._g_noise = GYRO_NOISE_DPS_RTHZ * math.sqrt(BANDWIDTH_HZ) * lsb_g  # counts rms
        self._a_noise = ACCEL_NOISE_UG_RTHZ * 1e-6 * math.sqrt(BANDWIDTH_HZ) * lsb_a
        self._walk = gyro_bias_walk_dps_rths * lsb_g  # counts / sqrt(s)
        self.bias_drift = np.zeros(3)  # gyro bias random walk on top of the model [count]
        # gyro and accelerometer as one 6-vector: (T K)⁻¹ block diagonal, biases, noise rms
        self._inv = np.zeros((6, 6))
        self._inv[:3, :3], self._inv[3:, 3:] = self._inv_g, self._inv_a
        self._bias = np.concatenate([model.gyro.bias, model.accel.bias]).astype(float)
        self._noise = np.repeat([self._g_noise, self._a_noise], 3)
        self._x = np.zeros(6)

    def sample(self, omega_body: np.ndarray, specific_force: np.ndarray, dt: float = 0.0,
               average_over: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """(gyro, accel) int16 counts; ``average_over`` reduces noise as a mean of n samples."""
        k = 1.0 / math.sqrt(max(1, average_over))
        # one draw for the walk and both noises: the same stream as three draws of 3
        if dt > 0:
            z = self.rng.standard_normal(9)
            self.bias_drift += self._walk * math.sqrt(dt) * z[:3]
            z = z[3:]
        else:
            z = self.rng.standard_normal(6)
        x = self._x
        x[:3], x[3:] = omega_body, specific_force
        y = self._inv @ x + self._bias + k * self._noise * z
        y[:3] += self.bias_drift
        r = _int16(y)
        return r[:3], r[3:]


def _int16(x: np.ndarray) -> np.ndarray:
    return np.rint(x).clip(-32768, 32767).astype(np.int16)
