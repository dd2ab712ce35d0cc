"""The two-wheeled inverted pendulum of Chapters 5 and 6: its parameters (Tables 5.1 and
6.1), the nonlinear model on a slope (6.1)-(6.4) — (5.1) on flat ground without friction —,
its linearisation (5.6)-(5.8) with the regular form (5.13)-(5.15), and the plant that
integrates it under two motors.

State x = [Ψ_W, Ψ̇_W, θ_p, θ̇_p] (wheel angle, wheel rate, body pitch, pitch rate); the
torque u is the two wheels' total [N·m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from twr.firmware._host import ffi, lib
from .constants import APPENDIX_C, G
from .motor import MotorParams

THESIS_X0_PITCH = 0.4363  # rad: the thesis's initial tilt (25°), Figure 5.9
SECTION_5_5_X0 = (0.02, 0.0, THESIS_X0_PITCH, 0.0)  # Section 5.5: x1 0.02, tilted, at rest
SECTION_6_3_X0 = (0.2, 0.0, 0.3142, 0.0)  # Section 6.3: y0 = [0.2, 0.3142, 0] as [Ψ_W, Ψ̇_W, θ_p, θ̇_p]
GROUND_RAD = 1.35  # the body's edge touches the floor (about 77°)


@dataclass(frozen=True)
class TwipParams:
    """Table 5.1 by default; every field in SI with its unit in its name (the robot file
    of ``twr design twip`` uses these names), the thesis's symbols as properties."""

    body_mass_kg: float = 1.008
    wheel_mass_kg: float = 0.179
    wheel_radius_m: float = 0.06
    cog_height_m: float = 0.09            # wheel axis to the body's centre of gravity
    wheel_inertia_kgm2: float = APPENDIX_C.J_M  # Table 5.1's 0.001032 is (C.15)'s J_M
    body_pitch_inertia_kgm2: float = 0.0027
    gravity_mps2: float = G
    # Chapter 6's extensions of (5.1) to (6.1); zero gives (5.1) back
    slope_rad: float = 0.0                # slope inclination, positive uphill ahead
    body_friction_nms: float = 0.0        # c_b, body driving friction [N·m·s/rad]
    rolling_friction_nms: float = 0.0     # c_r, wheel rolling friction [N·m·s/rad]

    M_B = property(lambda self: self.body_mass_kg)
    M_W = property(lambda self: self.wheel_mass_kg)
    R = property(lambda self: self.wheel_radius_m)
    L = property(lambda self: self.cog_height_m)
    J_W = property(lambda self: self.wheel_inertia_kgm2)
    J_P = property(lambda self: self.body_pitch_inertia_kgm2)
    alpha = property(lambda self: self.slope_rad)
    c_b = property(lambda self: self.body_friction_nms)
    c_r = property(lambda self: self.rolling_friction_nms)

    @cached_property
    def n(self) -> tuple[float, float, float, float]:
        """n1…n4 of (5.2) (computed once: the parameters are frozen)."""
        n1 = self.M_B * self.L ** 2 + self.J_P
        n2 = 2 * self.M_B * self.L * self.R
        n3 = self.M_B * self.gravity_mps2 * self.L
        n4 = 4 * (self.M_B + self.M_W) * self.R ** 2 + self.J_W
        return n1, n2, n3, n4


TABLE_5_1 = TwipParams()
# Table 6.1: the pendulum of Chapter 6, weighed again and with its body's and wheels' friction
TABLE_6_1 = TwipParams(body_mass_kg=1.036, wheel_mass_kg=0.18, body_friction_nms=0.2,
                       rolling_friction_nms=0.5)


def twip_model(p: TwipParams) -> dict:
    """(5.7)–(5.8) and the regular form (5.13)–(5.15) from n1…n4."""
    n1, n2, n3, n4 = p.n
    det = n1 * n4 - n2 * n2
    A = np.array([[0, 1, 0, 0], [0, 0, -n2 * n3 / det, 0], [0, 0, 0, 1], [0, 0, n3 * n4 / det, 0]], float)
    B = np.array([0, (n1 + n2) / det, 0, -(n2 + n4) / det], float)
    f_u2 = np.array([0, -n1 / det, 0, n2 / det], float)
    c = (n1 + n2) / (n2 + n4)
    Tr = np.eye(4)
    Tr[1, 3] = c
    A_bar = Tr @ A @ np.linalg.inv(Tr)
    B_bar = Tr @ B
    return {"n": (n1, n2, n3, n4), "det": det, "A": A, "B": B, "f_u2": f_u2, "c": c, "Tr": Tr,
            "A_bar": A_bar, "B_bar": B_bar, "B2": float(B_bar[3]), "n3_over_n24": n3 / (n2 + n4)}


def desired_pitch(p: TwipParams) -> float:
    """x2_d of (6.9) [rad]: the pitch at which the pendulum stands still on its slope."""
    return math.asin(2 * p.R * (p.M_B + p.M_W) / (p.M_B * p.L) * math.sin(p.alpha))


def slope_bounds(y: np.ndarray) -> tuple[float, float]:
    """ζ1 + ζ2 of (6.54) bounding the matched τ_M and ξ1 + ξ2 of (6.55) bounding the
    unmatched τ_W [N·m], at the outputs y = [Ω_W, θ_p, θ̇_p] (x4 = y3): the firmware's
    ``twr_slope_bounds``."""
    zeta, xi = ffi.new("float *"), ffi.new("float *")
    lib.twr_slope_bounds(ffi.new("float[3]", [float(v) for v in y]), zeta, xi)
    return zeta[0], xi[0]


def slope_torque(p: TwipParams) -> float:
    """c5 of (6.2) [N·m, both wheels]: the slope's pull on the robot, which the motors hold at
    rest at x2_d ((6.1) at rest reads n3·sin x2_d = u = c5)."""
    return 2 * p.gravity_mps2 * p.R * (p.M_B + p.M_W) * math.sin(p.alpha)


class Twip:
    """Plant (6.1) driven by two motors — (5.1) on flat ground without body and rolling
    friction — as the simulated board integrates it (``firmware/sim/twr_sim_plant.c``,
    semi-implicit Euler; the motors at the bridge's mean voltage): one plant for the virtual
    robots and ``twr design``'s simulations.  ``x`` is a view on its state (writable);
    ``step(duties, dt)`` and ``step_torque(u, dt)`` (perfect actuators) integrate it.  Past
    :data:`GROUND_RAD` the body lies on the floor (an inelastic stop); the wheels still turn
    under their motors."""

    GROUND_RAD = GROUND_RAD

    def __init__(self, params: TwipParams | None = None, motor: MotorParams | None = None,
                 x0=(0.0, 0.0, THESIS_X0_PITCH, 0.0), tau_w: float = 0.0) -> None:
        self.p = p = params or TwipParams()
        self.motor_params = mp = motor or MotorParams()
        self._c, self._m = ffi.new("twr_sim_twip_t *"), ffi.new("twr_sim_motor_t[2]")
        c = self._c
        c.M_B, c.M_W, c.R, c.L, c.J_W, c.J_P = p.M_B, p.M_W, p.R, p.L, p.J_W, p.J_P
        c.g, c.alpha, c.c_b, c.c_r = p.gravity_mps2, p.alpha, p.c_b, p.c_r
        c.x[0:4] = [float(v) for v in x0]
        for m in self._m:
            for k in ("K_T", "K_E", "R", "L", "B_M", "J_M", "T_c", "C_M", "supply_v"):
                setattr(m.p, k, getattr(mp, k))
            m.theta = c.x[0] - c.x[2]  # the encoders count the wheels against the body from x1 = 0
        self.x = np.frombuffer(ffi.buffer(c.x), float)
        self.tau_w = tau_w  # ground friction torque (unmatched uncertainty of (5.4), (6.1))

    # the ground's torque, the motors' internal friction beyond their model (matched, (6.1))
    tau_w = property(lambda self: self._c.tau_w, lambda self, v: setattr(self._c, "tau_w", float(v)))
    tau_m = property(lambda self: self._c.tau_m, lambda self, v: setattr(self._c, "tau_m", float(v)))
    theta_ddot = property(lambda self: self._c.theta_ddot)
    psi_ddot = property(lambda self: self._c.psi_ddot)
    torque = property(lambda self: self._c.torque)  # the wheels' total torque of the last step [N·m]

    def step(self, duties: tuple[float, float], dt: float) -> None:
        lib.twr_sim_twip_step(self._c, self._m, [float(d) for d in duties], dt)

    def step_torque(self, u: float, dt: float) -> None:
        """Integrate (6.1) over ``dt`` under the wheels' total torque ``u`` [N·m] as given
        (the thesis's simulations: perfect actuators), with the ground's ``tau_w``."""
        lib.twr_sim_twip_step_torque(self._c, self._m, float(u), dt)
