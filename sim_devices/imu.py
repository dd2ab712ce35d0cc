"""The processor-in-the-loop's MPU9250 (:mod:`.pil`: the PC's plant for the STM32 image that
takes its sensors from the PC): its gyro and accelerometer through the sensor error model
of :mod:`twr.models.imu` (thesis Table B.2, Appendix C.2.1).  The virtual robots' MPU9250
is the simulated board's (``firmware/sim/twr_sim_mpu.c``), on its SPI bus.

A calibrated vector is ``x = T K (raw − b)`` with ``K`` the
diagonal scale [SI/count], ``T`` the misalignment (accelerometer: 3 angles, upper
triangular; gyro: 6 angles) and ``b`` the bias [count].  The simulated sensor inverts it:
``raw = (T K)⁻¹ x_true + b + noise``, quantised to int16 and saturated.  Tolerances and noise
densities are the MPU9250 datasheet's (PS-MPU-9250A-01).
"""

from __future__ import annotations

import math
import numpy as np

from twr.models.imu import (
    ACCEL_LSB_PER_G,
    ACCEL_NOISE_UG_RTHZ,
    BANDWIDTH_HZ,
    GYRO_LSB_PER_DPS,
    GYRO_NOISE_DPS_RTHZ,
    ImuErrorModel,
)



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
