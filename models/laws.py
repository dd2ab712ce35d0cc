"""The robots' control laws, once, as plain functions of (state, gains): the pendulum's
state-feedback SMC (5.29)/(5.41), its static output feedback SMC on a slope (6.49), the
differential-drive robot's tracking SMC (4.41) and PID baseline, the wheel-speed PID of
Table 4.1 on its feed-forward, and the firmware's torque-to-duty inversion of (C.1), (C.5).

A law keeps no state of its own: what a controller integrates (the PIDs' integrals, the
last measurement) is passed in and handed back, so the simulator's firmware and
``twr design`` call the same functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .drive import TwmrParams, tracking_error
from .motor import MotorParams
from .pendulum import TwipParams, slope_bounds

# ---------------------------------------------------------------- the pendulum

SECTION_5_5_DELTA = (6.9, 2.2, 13.7)  # the sliding surface (5.36)
SECTION_5_5_RHO = 5.0                 # the reaching gain

@dataclass
class TwipSmc:
    """State-feedback SMC (5.18), (5.29) for x_d = 0, with a boundary layer ``eps``."""

    params: TwipParams
    delta1: float = SECTION_5_5_DELTA[0]
    delta2: float = SECTION_5_5_DELTA[1]
    delta3: float = SECTION_5_5_DELTA[2]
    rho: float = SECTION_5_5_RHO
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



# ---------------------------------------------------------------- the twmr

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


@dataclass(frozen=True)
class TwmrPidGains:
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


def twmr_pid(q: np.ndarray, q_d: np.ndarray, v_d: float, w_d: float, dt: float,
             integral: np.ndarray, g: TwmrPidGains = TwmrPidGains()
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u = [v, ω], q_e, the posture errors' integral after this step)."""
    qe = tracking_error(q, q_d)
    integral = np.clip(integral + qe * dt, -1.0, 1.0)  # anti-windup
    xe, ye, th_e = qe + g.ki * integral  # PI: each integral time 1/ki = 10 s
    v = v_d * math.cos(qe[2]) + g.kx * xe
    w = w_d + v_d * g.ky * ye + g.kth * th_e
    return np.array([v, w]), qe, integral


def wheel_pid(ref: float, omega: float, prev_omega: float | None, integral: float, dt: float,
              p: TwmrParams, m: MotorParams) -> tuple[float, float]:
    """Wheel-speed PID (Table 4.1) on top of the motor model's feed-forward duty: (duty,
    the error's integral after this step).

    The PID output is in 12-bit PWM counts (the Due's ``analogWriteResolution(12)``) per
    rad/s of error; the feed-forward (C.5 at steady state against the C.12 friction)
    carries the bulk of the duty.  ``prev_omega``: the last call's measurement (None on
    the first), for the derivative on the measurement: a step in the reference gives no kick."""
    err = ref - omega
    integral = max(-50.0, min(50.0, integral + err * dt))  # anti-windup
    deriv = 0.0 if prev_omega is None else -(omega - prev_omega) / dt
    pid = (p.kp * err + p.ki * integral + p.kd * deriv) / p.pwm_full
    ff = (m.K_E * ref + m.R / m.K_T * m.friction_torque(ref)) / m.supply_v
    return max(-1.0, min(1.0, ff + pid)), integral
