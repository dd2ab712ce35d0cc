"""Plants and on-board controllers of the three devices, with the thesis's numbers.

* :class:`Twip` — inverted pendulum, dynamics (5.1)/(5.3), state-feedback SMC (5.29) with
  the design of Section 5.5 (δ = 6.9, 2.2, 13.7; ρ = 5).
* :class:`Twmr` — differential-drive robot, kinematics (4.4)/(4.5), actuator map
  (4.15–4.17), tracking SMC (4.31–4.44) with K1 7, K2 10, ρ 4, δ 0.6 and bounds
  (4.55–4.56), wheel-speed PID Kp 30, Ki 5, Kd 2.5 (Table 4.1), references (4.50–4.54).
* :class:`Rig` — one motor on the bench of Figure C.8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twr.models.constants import APPENDIX_C, PWM_FULL
from twr.models.constants import G as GRAVITY  # standard gravity [m/s²]
from .motor import Motor, MotorParams

# ------------------------------------------------------------------------- TWIP

@dataclass(frozen=True)
class TwipParams:
    """Table 5.1."""

    M_B: float = 1.008      # body mass [kg]
    M_W: float = 0.179      # wheel mass [kg]
    R: float = 0.06         # wheel radius [m]
    L: float = 0.09         # wheel axis to body CoG [m]
    J_W: float = APPENDIX_C.J_M  # wheel inertia [kg·m²]: Table 5.1's 0.001032 is (C.15)'s J_M
    J_P: float = 0.0027     # body pitch inertia [kg·m²]
    # Chapter 6's extensions of (5.1) to (6.1); zero gives (5.1) back
    alpha: float = 0.0      # slope inclination [rad], positive uphill ahead
    c_b: float = 0.0        # body driving friction [N·m·s/rad]
    c_r: float = 0.0        # wheel rolling friction [N·m·s/rad]

    @property
    def n(self) -> tuple[float, float, float, float]:
        """n1…n4 of (5.2)."""
        n1 = self.M_B * self.L ** 2 + self.J_P
        n2 = 2 * self.M_B * self.L * self.R
        n3 = self.M_B * GRAVITY * self.L
        n4 = 4 * (self.M_B + self.M_W) * self.R ** 2 + self.J_W
        return n1, n2, n3, n4


@dataclass
class TwipSmc:
    """State-feedback SMC (5.18), (5.29) for x_d = 0, with a boundary layer ``eps``."""

    params: TwipParams
    delta1: float = 6.9
    delta2: float = 2.2
    delta3: float = 13.7
    rho: float = 5.0
    eps: float = 0.05  # σ/(|σ|+eps) replaces sgn(σ) against chattering (Remark 4.6 applied here)

    def __call__(self, x: np.ndarray) -> tuple[float, float]:
        """(u [N·m] total wheel torque, σ) for state x = [Ψ_W, Ψ̇_W, θ_p, θ̇_p]."""
        n1, n2, n3, n4 = self.params.n
        det = n1 * n4 - n2 * n2
        c = (n1 + n2) / (n2 + n4)
        b2 = -(n2 + n4) / det
        w1, w2, w3, w4 = x[0], x[1] + c * x[3], x[2], x[3]  # ω = T_r e (5.12, 5.13)
        sigma = self.delta1 * w1 + self.delta2 * w2 + self.delta3 * w3 + w4
        beta = abs(x[3]) / 40 + 7 / 200 * math.sin(x[3]) ** 2          # (5.35)
        gamma = 217.6284 * (11 / 200 * abs(x[1]) + 6 / 125 * math.sin(x[1]) ** 2) + 5.0
        gain = abs(b2) * beta + (abs(self.delta2) + 1) * gamma + self.rho
        inner = (self.delta1 * w2 + (n3 * n4 / det + n3 / (n2 + n4) * self.delta2) * w3
                 + (self.delta3 - c * self.delta1) * w4 + gain * sigma / (abs(sigma) + self.eps))
        return -inner / b2, sigma


# Table 6.1: the pendulum of Chapter 6, weighed again and with its body's and wheels' friction
TABLE_6_1 = TwipParams(M_B=1.036, M_W=0.18, c_b=0.2, c_r=0.5)
SOFC_X0 = (0.2, 0.0, 0.3142, 0.0)  # Section 6.3: y0 = [0.2, 0.3142, 0] in the state order of (5.1)


def desired_pitch(p: TwipParams) -> float:
    """x2_d of (6.9) [rad]: the pitch at which the pendulum stands still on its slope."""
    return math.asin(2 * p.R * (p.M_B + p.M_W) / (p.M_B * p.L) * math.sin(p.alpha))


def slope_bounds(y: np.ndarray) -> tuple[float, float]:
    """ζ1 + ζ2 of (6.54) bounding the matched τ_M and ξ1 + ξ2 of (6.55) bounding the
    unmatched τ_W [N·m], at the outputs y = [Ω_W, θ_p, θ̇_p] (x4 = y3)."""
    s = math.sin(y[2])
    return (0.25 * abs(s) + 0.4 * float(np.linalg.norm(y)),
            0.005 * s * s + 0.001 * s * s * abs(y[0]))


@dataclass
class TwipSofc:
    """Static output feedback SMC of Chapter 6: the control law (6.49) on the outputs
    y = [Ω_W, θ_p, θ̇_p] only (6.6), with the constants Section 6.3 states: the linear model
    (6.53) for the 5° slope, K1 = 9.9, K2 = 7.6 (Assumption 6.2), the uncertainty bounds
    (6.54)-(6.55) with L_ζ1 = 0.5, L_ξ1 = 0.01, δ = 7.7626 and ρ = 10.

    The transform T of (6.12) and the matrices of (6.57) are computed, not copied: T's first
    row annihilates B, its last is [K1, K2, 0, 1], so the switching function (6.31) is
    σ = Γ e_y with Γ = [K1, K2, 1].  Away from the sliding surface the unmeasured wheel rate
    is reconstructed as x̂ = Θ2 Ĉ2⁻¹ y (6.48, with (T e_x)_1 = 0).  ``eps`` is the boundary
    layer replacing σ/‖σ‖ by σ/(|σ| + eps): with the law's switching gain of 2972.7 and a
    10 ms control task, a thin layer chatters between the PWM limits."""

    x2d: float = 0.1368
    A: np.ndarray = field(default_factory=lambda: np.array(
        [[0, 0, 1, 0], [0, 0, 0, 1], [0, -113.12, -63.612, 50.483], [0, 190.91, 62.595, -67.085]]))
    B: np.ndarray = field(default_factory=lambda: np.array([0, 0, 252.41, -335.42]))
    E: np.ndarray = field(default_factory=lambda: np.array([0, 0, -127.22, 125.19]))
    K1: float = 9.9
    K2: float = 7.6
    L_zeta: float = 0.5
    L_xi: float = 0.01
    delta: float = 7.7626
    rho: float = 10.0
    eps: float = 7.0

    C = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])  # y = C x (6.6)

    def __post_init__(self) -> None:
        b3, b4 = self.B[2], self.B[3]
        self.T = np.array([[0, 0, -1, b3 / b4], [1, 0, 0, 0], [0, 1, 0, 0], [self.K1, self.K2, 0, 1]])
        t_inv = np.linalg.inv(self.T)
        self.C2 = (self.C @ t_inv)[:, 1:]                       # Ĉ2 of (6.14)
        self.reconstruct = t_inv[:, 1:] @ np.linalg.inv(self.C2)  # Θ2 Ĉ2⁻¹ of (6.48)
        self.gamma = np.array([self.K1, self.K2, 1.0])
        self.gcb = float(self.gamma @ self.C @ self.B)
        self.gce = float(self.gamma @ self.C @ self.E)
        self.gca = self.gamma @ self.C @ self.A
        self.constant_gain = ((abs(self.gcb) * self.L_zeta + abs(self.gce) * self.L_xi
                               + float(np.linalg.norm(self.gca))) * self.delta + self.rho)

    def regular_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T A T⁻¹, T B, T E) of (6.15)-(6.16), printed in (6.57)."""
        t_inv = np.linalg.inv(self.T)
        return self.T @ self.A @ t_inv, self.T @ self.B, self.T @ self.E

    def __call__(self, y: np.ndarray) -> tuple[float, float]:
        """(u [N·m] total wheel torque, σ) for outputs y = [Ω_W, θ_p, θ̇_p]."""
        x_hat = self.reconstruct @ y
        sigma = float(self.gamma @ (y - np.array([0.0, self.x2d, 0.0])))  # (6.31), x_d of 6.3
        zeta, xi = slope_bounds(y)  # x̂4 = y3: ζ1 and ξ1 at the reconstruction are at y
        gain = abs(self.gcb) * zeta + abs(self.gce) * xi + self.constant_gain
        # (6.49); its x_d terms cancel: Θ2 (T x_d)_2 = x_d since (T x_d)_1 = 0, and ẋ_d = 0
        inner = float(self.gca @ x_hat) + gain * sigma / (abs(sigma) + self.eps)
        return -inner / self.gcb, sigma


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


class Twip:
    """Plant (6.1) driven by two motors — (5.1) on flat ground without body and rolling
    friction; ``step(duties, dt)`` integrates it.  Past ``GROUND_RAD`` the body lies on
    the floor (an inelastic stop); the wheels still turn under their motors."""

    GROUND_RAD = 1.35  # the body's edge touches the floor (about 77°)

    def __init__(self, params: TwipParams | None = None, motor: MotorParams | None = None,
                 x0=(0.0, 0.0, 0.4363, 0.0), tau_w: float = 0.0) -> None:
        self.p = params or TwipParams()
        self.motor_params = motor or MotorParams()
        self.x = np.array(x0, dtype=float)
        self.motors = [Motor(self.motor_params), Motor(self.motor_params)]
        self.tau_w = tau_w  # ground friction torque (unmatched uncertainty of (5.4), (6.1))
        self.tau_m = 0.0    # motors' internal friction beyond their model (matched, (6.1))
        self.theta_ddot = 0.0
        self.psi_ddot = 0.0
        for m in self.motors:  # the encoders count the wheels against the body from x1 = 0
            m.theta = self.x[0] - self.x[2]

    def step(self, duties: tuple[float, float], dt: float) -> None:
        x1, x2, x3, x4 = self.x
        rel = x2 - x4  # motor shaft speed relative to the body
        u = 0.0
        for m, d in zip(self.motors, duties):
            m.omega = rel
            p = m.params
            m.electrical_step(max(-1.0, min(1.0, d)) * p.supply_v, dt)
            u += p.K_T * m.current - p.friction_torque(rel)
        u += self.tau_m
        p = self.p
        n1, n2, n3, n4 = p.n
        c = math.cos(x3 + p.alpha)
        s = math.sin(x3 + p.alpha)
        c5 = 2 * GRAVITY * p.R * (p.M_B + p.M_W) * math.sin(p.alpha)  # (6.2)
        # (6.1): [c1, c2 c; c2 c, c4] [θ̈; Ω̈] = [c3 sin θ − u − c_b θ̇;
        #        u + c_b θ̇ − c_r Ω̇ − τ_W + c2 s θ̇² − c5]  (the motors' τ_M is inside u)
        det = n1 * n4 - (n2 * c) ** 2
        r1 = n3 * math.sin(x3) - u - p.c_b * x4
        r2 = u + p.c_b * x4 - p.c_r * x2 - self.tau_w + n2 * s * x4 * x4 - c5
        th_dd = (n4 * r1 - n2 * c * r2) / det
        ps_dd = (n1 * r2 - n2 * c * r1) / det
        if abs(x3) >= self.GROUND_RAD and x3 * th_dd >= 0:  # lying on the floor
            x3, x4, th_dd = math.copysign(self.GROUND_RAD, x3), 0.0, 0.0
            ps_dd = r2 / n4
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
        f_earth = np.array([a_fwd * math.cos(al), 0.0, GRAVITY + a_fwd * math.sin(al)])
        c, s = math.cos(th), math.sin(th)
        f_body = np.array([c * f_earth[0] - s * f_earth[2], 0.0, s * f_earth[0] + c * f_earth[2]])
        return np.array([0.0, w, 0.0]), f_body


FRICTION_SPEED_RAD_S = 0.1   # below this relative speed the firmware deems a motor at rest
FRICTION_TORQUE_MIN = 0.005  # [N·m] per motor: smaller requests at rest get no break-away push


def torque_to_duty(u_total: float, rel_speed: float, motor: MotorParams,
                   compensate_friction: bool = False) -> float:
    """Firmware's inversion of (C.1), (C.5) at steady current: duty for half of ``u_total``.

    ``compensate_friction``: each motor also supplies its Coulomb torque ``T_c`` (C.12, the
    k_s of ``twr identify``) in the direction it turns, or at rest in the direction asked
    for.  Without it the pendulum's small corrections vanish in the dead band and it
    limit-cycles by ±0.015 rad even on the true state (#14)."""
    tau = 0.5 * u_total
    if compensate_friction:
        if abs(rel_speed) > FRICTION_SPEED_RAD_S:
            tau += math.copysign(motor.T_c, rel_speed)
        elif abs(tau) > FRICTION_TORQUE_MIN:
            tau += math.copysign(motor.T_c, tau)
    v = motor.R * tau / motor.K_T + motor.K_E * rel_speed
    return max(-1.0, min(1.0, v / motor.supply_v))


# ------------------------------------------------------------------------- TWMR

@dataclass(frozen=True)
class TwmrParams:
    """Table 4.1 and the robot's mass (Section 4.4)."""

    d: float = 0.12        # wheel diameter [m]
    W: float = 0.23        # wheel separation [m]
    mass: float = 0.674    # [kg]
    K1: float = 7.0
    K2: float = 10.0
    rho: float = 4.0
    delta: float = 0.6
    kp: float = 30.0       # wheel-speed PID, output in 8-bit PWM counts per rad/s
    ki: float = 5.0
    kd: float = 2.5
    pwm_full: float = float(PWM_FULL)  # PID output unit: counts of the Due's 12-bit PWM


# (4.52) at t = 0: (x, y)' = (0.12, 0.06) m/s, so the reference heads atan2(0.06, 0.12) =
# 26.6°; Case 3 prints θ_d(0) = 1.3963 rad (80°), from which (4.57)-(4.58) integrate to
# another curve (at 8 s (0.012, 0.739) where (4.52) gives (0.600, 0.430))
LEMNISCATE_HEADING_RAD = math.atan2(0.06, 0.12)
LEMNISCATE_PRINTED_HEADING_RAD = 1.3963
LEMNISCATE_PERIOD_S = 20 * math.pi  # sin(t/10) of (4.52): one whole figure of eight

TRAJECTORIES = {
    # name: (q_d(0), q(0)) — initial postures of Section 4.5.1; the lemniscate's reference
    # heading is (4.52)'s tangent, not the printed 80° (see above)
    "line": ((0.0, 0.0, 0.7854), (-0.2, -0.2, 1.5708)),
    "circle": ((0.0, 0.0, 1.5708), (0.28, -0.25, 2.18)),
    "lemniscate": ((0.0, 0.0, LEMNISCATE_HEADING_RAD), (-0.6, -0.5, 0.7854)),
}


def lemniscate_4_52(t: float) -> tuple[float, float]:
    """(x_d, y_d) [m] of (4.52) with f_lc = 0.6."""
    return 0.6 * math.sin(t / 5), 0.6 * math.sin(t / 10)


def reference(name: str, t: float) -> tuple[float, float]:
    """(v_d [m/s], ω_d [rad/s]) from (4.50)–(4.54), (4.57)–(4.58)."""
    if name == "line":
        f = 0.1414
        return math.hypot(f, f), 0.0
    if name == "circle":
        f = 0.8
        return 0.25 * f, f
    if name == "lemniscate":
        f = 0.6
        c2, c1 = math.cos(0.2 * t), math.cos(0.1 * t)
        s2, s1 = math.sin(0.2 * t), math.sin(0.1 * t)
        v = f * math.sqrt(0.04 * c2 ** 2 + 0.01 * c1 ** 2)
        w = (4 * s2 * c1 - 2 * s1 * c2) / (40 * c2 ** 2 + 10 * c1 ** 2)
        return v, w
    raise ValueError(f"unknown trajectory {name!r}; use line, circle or lemniscate")


def tracking_error(q: np.ndarray, q_d: np.ndarray) -> np.ndarray:
    """q_e = [x_e, y_e, θ_e] of (4.22): the reference posture in the robot's frame."""
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = q_d[0] - q[0], q_d[1] - q[1]
    th_e = math.atan2(math.sin(q_d[2] - q[2]), math.cos(q_d[2] - q[2]))
    return np.array([c * dx + s * dy, -s * dx + c * dy, th_e])


def uncertainty_bounds(qe: np.ndarray, v_d: float, w_d: float) -> tuple[float, float]:
    """ϖ of (4.55) bounding ‖Φ‖ and γ of (4.56) bounding ‖Ψ‖."""
    return (0.8 * float(np.linalg.norm(qe)) + 0.5 * abs(v_d * w_d),
            0.1 * math.sin(qe[2]) ** 2)


def twmr_smc(q: np.ndarray, q_d: np.ndarray, v_d: float, w_d: float, p: TwmrParams):
    """Tracking SMC (4.41); returns (u = [v, ω], q_e, σ)."""
    qe = tracking_error(q, q_d)
    xe, ye, th_e = qe
    k = p.K2 / (1 + ye * ye)
    sigma = np.array([xe, p.K1 * th_e + p.K2 * math.atan(ye)])      # (4.31)
    gamma_m = np.array([[1, 0, 0], [0, k, p.K1]])                   # (4.42)
    lam = np.array([[-1, ye], [0, -(p.K1 + k * xe)]])               # (4.43)
    a = q_d[2] - th_e
    xi = np.array([[-math.cos(a), -math.sin(a), 0],
                   [k * math.sin(a), -k * math.cos(a), -p.K1]])     # (4.44)
    varpi, gamma = uncertainty_bounds(qe, v_d, w_d)
    gain = np.linalg.norm(lam, 2) * varpi + np.linalg.norm(xi, 2) * gamma + p.rho
    drift = gamma_m @ np.array([v_d * math.cos(th_e), v_d * math.sin(th_e), w_d])
    u = -np.linalg.solve(lam, drift + gain * sigma / (np.linalg.norm(sigma) + p.delta))
    return u, qe, sigma


@dataclass
class TwmrPid:
    """The PID baseline of Section 4.5 (the thesis compares its SMC with "a conventional PID
    control law" [148] without giving it): a PID on each posture error of (4.22) in
    Kanayama's tracking structure, feeding the same wheel PIDs as the SMC,

        v = v_d cos θ_e + PID_x(x_e),    ω = ω_d + v_d PID_y(y_e) + PID_θ(θ_e).

    Gains: the straight-line linearisation critically damped at 1 rad/s for v_d = 0.2 m/s
    (k_θ = 2 /s, k_y = 25 /m², k_x = 1 /s), each with an integral of time 10 s, no
    derivative (the encoders' rates are too coarse to differentiate)."""

    kx: float = 1.0
    ky: float = 25.0
    kth: float = 2.0
    ki: float = 0.1

    def __post_init__(self) -> None:
        self.integral = np.zeros(3)

    def __call__(self, q: np.ndarray, q_d: np.ndarray, v_d: float, w_d: float,
                 dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(u = [v, ω], q_e)."""
        qe = tracking_error(q, q_d)
        self.integral = np.clip(self.integral + qe * dt, -1.0, 1.0)  # anti-windup
        xe, ye, th_e = qe + self.ki * self.integral  # PI: each integral time 1/ki = 10 s
        v = v_d * math.cos(qe[2]) + self.kx * xe
        w = w_d + v_d * self.ky * ye + self.kth * th_e
        return np.array([v, w]), qe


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


class WheelPid:
    """Wheel-speed PID (Table 4.1) on top of the motor model's feed-forward duty.

    The PID output is in 8-bit PWM counts (Arduino ``analogWrite``) per rad/s of error;
    the feed-forward (C.5 at steady state against the C.12 friction) carries the bulk of the duty.
    """

    def __init__(self, p: TwmrParams, motor: MotorParams) -> None:
        self.p = p
        self.m = motor
        self.integral = 0.0
        self.prev: float | None = None

    def __call__(self, ref: float, omega: float, dt: float) -> float:
        err = ref - omega
        self.integral = max(-50.0, min(50.0, self.integral + err * dt))  # anti-windup
        # derivative on the measurement: a step in the reference gives no kick
        deriv = 0.0 if self.prev is None else -(omega - self.prev) / dt
        self.prev = omega
        pid = (self.p.kp * err + self.p.ki * self.integral + self.p.kd * deriv) / self.p.pwm_full
        m = self.m
        ff = (m.K_E * ref + m.R / m.K_T * m.friction_torque(ref)) / m.supply_v
        return max(-1.0, min(1.0, ff + pid))


class Twmr:
    """Unicycle (4.4) on two motors; the robot's mass loads each wheel."""

    def __init__(self, p: TwmrParams | None = None, motor: MotorParams | None = None,
                 q0=(0.0, 0.0, 0.0)) -> None:
        self.p = p or TwmrParams()
        base = motor or MotorParams()
        r = self.p.d / 2
        loaded = base.with_(J_M=base.J_M + 0.5 * self.p.mass * r * r)
        self.motors = [Motor(loaded), Motor(loaded)]  # left, right
        self.q = np.array(q0, dtype=float)
        self.v = self.w = 0.0  # linear [m/s] and angular [rad/s] velocity

    def step(self, duties: tuple[float, float], dt: float, matched: np.ndarray | None = None,
             slip: np.ndarray | None = None) -> None:
        """``matched``: Φ of (4.5) [m/s, rad/s], entering where u does — through the wheels,
        as the load torque that would shift each wheel's steady speed by (4.17)·Φ;
        ``slip``: Ψ of (4.5) [m/s, m/s, rad/s], straight on the posture, unseen by the encoders."""
        loads = (0.0, 0.0)
        if matched is not None:
            m = self.motors[0].params
            stiffness = m.B_M + m.K_T * m.K_E / m.R  # steady-state dT/dω at fixed voltage
            loads = tuple(-stiffness * dw for dw in self.wheel_refs(matched))
        for m, d, load in zip(self.motors, duties, loads):
            m.step(d, dt, load)
        wl, wr = self.motors[0].omega, self.motors[1].omega
        v = self.p.d * (wr + wl) / 4                      # (4.13)
        w = self.p.d * (wr - wl) / (2 * self.p.W)         # (4.14)
        th = self.q[2]
        self.q += dt * np.array([v * math.cos(th), v * math.sin(th), w])
        if slip is not None:
            self.q += dt * slip                           # unmatched Ψ of (4.5)
        self.v, self.w = v, w

    def wheel_refs(self, u: np.ndarray) -> tuple[float, float]:
        """Actuator map (4.17): wheel rates [rad/s] for u = [v, ω]."""
        d, W = self.p.d, self.p.W
        return (2 * u[0] - W * u[1]) / d, (2 * u[0] + W * u[1]) / d


# ------------------------------------------------------------------------- rig

class Rig:
    """One motor on the bench (Figure C.8), PWM-resolved."""

    def __init__(self, motor: MotorParams | None = None, pwm_hz: float = 490.0,
                 decay: str = "slow") -> None:
        self.motor = Motor(motor or MotorParams(), pwm_hz=pwm_hz, decay=decay)

    def step(self, duty: float, dt: float) -> None:
        self.motor.step(duty, dt)
