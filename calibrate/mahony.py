"""Mahony's nonlinear complementary filter (Mahony, Hamel & Pflimlin 2008; thesis App. C.2.1).

Quaternions are w-first and rotate sensor-frame vectors into the earth frame (ENU, z up),
so a sensor at rest and level measures specific force +g along its z axis.
"""

from __future__ import annotations

import math

import numpy as np


class Mahony:
    """Attitude from gyro [rad/s] and accelerometer [any unit] with a PI correction.

    ``kp`` [1/s] pulls the estimate toward the accelerometer's gravity direction;
    ``ki`` [1/s²] integrates the error into a gyro bias estimate.
    """

    def __init__(self, kp: float = 1.0, ki: float = 0.05, q0=(1.0, 0.0, 0.0, 0.0)) -> None:
        self.kp = kp
        self.ki = ki
        self.q = np.array(q0, dtype=float)
        self.bias = np.zeros(3)  # integral term: estimated gyro bias [rad/s] (negated)

    def update(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
        """Advance by ``dt`` seconds; returns the quaternion (w, x, y, z)."""
        w, x, y, z = self.q
        gx, gy, gz = gyro
        n = math.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
        if n > 0:
            ax, ay, az = accel[0] / n, accel[1] / n, accel[2] / n
            # gravity direction (earth z) expressed in the sensor frame
            vx = 2 * (x * z - w * y)
            vy = 2 * (w * x + y * z)
            vz = w * w - x * x - y * y + z * z
            ex, ey, ez = ay * vz - az * vy, az * vx - ax * vz, ax * vy - ay * vx
            if self.ki > 0:
                self.bias += self.ki * dt * np.array((ex, ey, ez))
            gx += self.kp * ex + self.bias[0]
            gy += self.kp * ey + self.bias[1]
            gz += self.kp * ez + self.bias[2]
        hx, hy, hz = 0.5 * dt * gx, 0.5 * dt * gy, 0.5 * dt * gz
        q = np.array((w - x * hx - y * hy - z * hz, x + w * hx + y * hz - z * hy,
                      y + w * hy - x * hz + z * hx, z + w * hz + x * hy - y * hx))
        self.q = q / math.sqrt(q @ q)
        return self.q

    @property
    def euler(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) [rad], aerospace ZYX convention."""
        w, x, y, z = self.q
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return roll, pitch, yaw
