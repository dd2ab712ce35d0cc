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
from .motor import Motor, MotorParams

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


def _right_sides(p: TwipParams, x, u: float, tau_w: float) -> tuple[float, float, float]:
    """(r1, r2, n2·cos(θ + α)) of (6.1)'s two rows."""
    _, x2, x3, x4 = x
    n1, n2, n3, n4 = p.n
    s = math.sin(x3 + p.alpha)
    c5 = slope_torque(p)
    r1 = n3 * math.sin(x3) - u - p.c_b * x4
    r2 = u + p.c_b * x4 - p.c_r * x2 - tau_w + n2 * s * x4 * x4 - c5
    return r1, r2, n2 * math.cos(x3 + p.alpha)


def accelerations(p: TwipParams, x, u: float, tau_w: float = 0.0) -> tuple[float, float]:
    """(θ̈_p, Ψ̈_W) of (6.1) at state x under the wheels' torque u [N·m] (the motors' τ_M
    inside it) and the ground's τ_W:

        [n1, n2 c; n2 c, n4] [θ̈; Ψ̈] = [n3 sin θ − u − c_b θ̇;
                                       u + c_b θ̇ − c_r Ψ̇ − τ_W + n2 s θ̇² − c5]

    with c = cos(θ + α), s = sin(θ + α) and c5 of (6.2)."""
    n1, _, _, n4 = p.n
    r1, r2, n2c = _right_sides(p, x, u, tau_w)
    det = n1 * n4 - n2c ** 2
    return (n4 * r1 - n2c * r2) / det, (n1 * r2 - n2c * r1) / det


class Twip:
    """Plant (6.1) driven by two motors — (5.1) on flat ground without body and rolling
    friction; ``step(duties, dt)`` integrates it (semi-implicit Euler).  Past
    :data:`GROUND_RAD` the body lies on the floor (an inelastic stop); the wheels still turn
    under their motors.  The simulator's robot and ``twr design twip``'s simulation are
    this plant."""

    GROUND_RAD = GROUND_RAD

    def __init__(self, params: TwipParams | None = None, motor: MotorParams | None = None,
                 x0=(0.0, 0.0, THESIS_X0_PITCH, 0.0), tau_w: float = 0.0) -> None:
        self.p = params or TwipParams()
        self.motor_params = motor or MotorParams()
        self.x = np.array(x0, dtype=float)
        self.motors = [Motor(self.motor_params), Motor(self.motor_params)]
        self.tau_w = tau_w  # ground friction torque (unmatched uncertainty of (5.4), (6.1))
        self.tau_m = 0.0    # motors' internal friction beyond their model (matched, (6.1))
        self.theta_ddot = 0.0
        self.psi_ddot = 0.0
        self.torque = 0.0   # the wheels' total torque of the last step [N·m]
        for m in self.motors:  # the encoders count the wheels against the body from x1 = 0
            m.theta = self.x[0] - self.x[2]

    def step(self, duties: tuple[float, float], dt: float) -> None:
        rel = self.x[1] - self.x[3]  # motor shaft speed relative to the body
        u = 0.0
        for m, d in zip(self.motors, duties):
            m.omega = rel
            p = m.params
            m.electrical_step(max(-1.0, min(1.0, d)) * p.supply_v, dt)
            u += p.K_T * m.current - p.friction_torque(rel)
        self.step_torque(u + self.tau_m, dt)

    def step_torque(self, u: float, dt: float) -> None:
        """Integrate (6.1) over ``dt`` under the wheels' total torque ``u`` [N·m] as given
        (the thesis's simulations: perfect actuators), with the ground's ``tau_w``."""
        x1, x2, x3, x4 = self.x
        self.torque = u
        th_dd, ps_dd = accelerations(self.p, self.x, u, self.tau_w)
        if abs(x3) >= self.GROUND_RAD and x3 * th_dd >= 0:  # lying on the floor
            r2 = _right_sides(self.p, self.x, u, self.tau_w)[1]
            x3, x4, th_dd = math.copysign(self.GROUND_RAD, x3), 0.0, 0.0
            ps_dd = r2 / self.p.n[3]
        x4 += th_dd * dt
        x2 += ps_dd * dt
        x3 += x4 * dt
        x1 += x2 * dt
        self.x[:] = (x1, x2, x3, x4)
        self.theta_ddot, self.psi_ddot = th_dd, ps_dd
        for m in self.motors:
            m.theta = x1 - x3

    def stand_up(self) -> None:
        """Put upright and at rest where it lies (someone picked it up)."""
        self.x[1:] = 0.0
        for m in self.motors:
            m.omega, m.current = 0.0, 0.0
            m.theta = self.x[0] - self.x[2]

    def imu_truth(self) -> tuple[np.ndarray, np.ndarray]:
        """Body rate [rad/s] and specific force [m/s²] at the IMU (on the axis, pitch about y)."""
        th, w = self.x[2], self.x[3]
        a_fwd = self.p.R * self.psi_ddot  # axle acceleration, along the slope
        # specific force = a − g, in the body frame pitched by θ about y
        al = self.p.alpha
        f_earth = np.array([a_fwd * math.cos(al), 0.0, self.p.gravity_mps2 + a_fwd * math.sin(al)])
        c, s = math.cos(th), math.sin(th)
        f_body = np.array([c * f_earth[0] - s * f_earth[2], 0.0, s * f_earth[0] + c * f_earth[2]])
        return np.array([0.0, w, 0.0]), f_body
