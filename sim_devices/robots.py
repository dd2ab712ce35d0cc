"""What the virtual devices add to the thesis's physics (:mod:`twr.models`): the
disturbances of (6.1) and (4.5) drawn at random, the state the firmware's PIDs keep
between control ticks, and the motor on the bench of Figure C.8.

The plants are :class:`twr.models.pendulum.Twip` and :class:`twr.models.drive.Twmr`; the
laws are :mod:`twr.models.laws`.
"""

from __future__ import annotations

import math

import numpy as np

from twr.models.motor import Motor, MotorParams
from twr.models.pendulum import slope_bounds
from twr.models.laws import uncertainty_bounds

SOFC_X0 = (0.2, 0.0, 0.3142, 0.0)  # Section 6.3: y0 = [0.2, 0.3142, 0] in the state order of (5.1)


class TwipDisturbance:
    """Matched τ_M and unmatched τ_W of (6.1) at ``level`` (0…1) of their bounds (6.54) and
    (6.55), swinging slowly with phases drawn from ``rng``."""

    def __init__(self, rng: np.random.Generator, level: float) -> None:
        self.level = level
        self.rate = rng.uniform(0.2, 1.0, 2)
        self.phase = rng.uniform(0, 2 * math.pi, 2)

    def __call__(self, t: float, x: np.ndarray) -> tuple[float, float]:
        """(τ_M, τ_W) [N·m] for the state x = [Ψ_W, Ψ̇_W, θ_p, θ̇_p]."""
        zeta, xi = slope_bounds(np.array([x[0], x[2], x[3]]))
        a = self.rate * t + self.phase
        return self.level * zeta * math.cos(a[0]), self.level * xi * math.cos(a[1])


class TwmrDisturbance:
    """Matched Φ and unmatched Ψ of (4.5) at ``level`` (0…1) of their bounds (4.55–4.56),
    in slowly turning directions drawn from ``rng``."""

    def __init__(self, rng: np.random.Generator, level: float) -> None:
        self.level = level
        self.rate = rng.uniform(0.2, 1.0, 3)       # direction turn rates [rad/s]
        self.phase = rng.uniform(0, 2 * math.pi, 3)

    def __call__(self, t: float, qe: np.ndarray, v_d: float, w_d: float):
        a = self.rate * t + self.phase
        varpi, gamma = uncertainty_bounds(qe, v_d, w_d)
        phi = self.level * varpi * np.array([math.cos(a[0]), math.sin(a[0])])
        u = np.array([math.cos(a[1]) * math.cos(a[2]), math.sin(a[1]) * math.cos(a[2]),
                      math.sin(a[2])])
        return phi, self.level * gamma * u


# ------------------------------------------------------------------------- rig

class Rig:
    """One motor on the bench (Figure C.8), PWM-resolved."""

    def __init__(self, motor: MotorParams | None = None, pwm_hz: float = 490.0,
                 decay: str = "slow") -> None:
        self.motor = Motor(motor or MotorParams(), pwm_hz=pwm_hz, decay=decay)

    def step(self, duty: float, dt: float) -> None:
        self.motor.step(duty, dt)
