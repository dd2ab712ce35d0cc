"""The differential-drive robot of Chapter 4: Table 4.1, the unicycle kinematics (4.4)
with the wheel map (4.13)-(4.17), the posture error (4.22) and the reference trajectories
(4.50)-(4.58) of Section 4.5.1.  Posture q = [x, y, θ] [m, m, rad]."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twr.firmware._host import ffi, lib
from .constants import PWM_FULL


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
    kp: float = 30.0       # wheel-speed PID, output in 12-bit PWM counts per rad/s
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
    """q_e = [x_e, y_e, θ_e] of (4.22): the reference posture in the robot's frame (the
    firmware's ``twr_tracking_error``)."""
    qe = ffi.new("float[3]")
    lib.twr_tracking_error(ffi.new("float[]", list(map(float, q))), ffi.new("float[]", list(map(float, q_d))), qe)
    return np.frombuffer(ffi.buffer(qe), np.float32).astype(float)


def unicycle_step(q: np.ndarray, v: float, w: float, dt: float) -> np.ndarray:
    """(4.4) / (4.19) over ``dt`` at constant v, ω, integrated exactly (an arc)."""
    x, y, th = q
    if abs(w * dt) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), th])
    th1 = th + w * dt
    return np.array([x + v / w * (math.sin(th1) - math.sin(th)), y - v / w * (math.cos(th1) - math.cos(th)), th1])


def simulate_kinematic(trajectory: str, law, seconds: float, period_s: float = 0.01, q_d0=None, q0=None) -> dict:
    """The thesis's idealised simulation of Section 4.5.1: the unicycle (4.4) with perfect
    actuators (u = [v, ω] applied as commanded) chasing the reference (4.19) driven by
    (4.53)–(4.58), under ``law`` (q, q_d, v_d, ω_d) -> (u, q_e, σ) every ``period_s``, from
    the postures of Section 4.5.1 (or ``q_d0``, ``q0``).  Arrays over the samples."""
    qd_init, q_init = TRAJECTORIES[trajectory]
    q_d = np.array(q_d0 if q_d0 is not None else qd_init, float)
    q = np.array(q0 if q0 is not None else q_init, float)
    n = int(round(seconds / period_s)) + 1
    out = {k: np.zeros((n, 3)) for k in ("q", "q_d", "q_e")}
    out.update({k: np.zeros(n) for k in ("t", "v_d", "w_d", "v", "w", "sigma1", "sigma2")})
    for k in range(n):
        t = k * period_s
        v_d, w_d = reference(trajectory, t)
        u, qe, sigma = law(q, q_d, v_d, w_d)
        for key, val in (("t", t), ("q", q), ("q_d", q_d), ("q_e", qe), ("v_d", v_d), ("w_d", w_d),
                         ("v", u[0]), ("w", u[1]), ("sigma1", sigma[0]), ("sigma2", sigma[1])):
            out[key][k] = val
        q = unicycle_step(q, float(u[0]), float(u[1]), period_s)
        v_mid, w_mid = reference(trajectory, t + period_s / 2)
        q_d = unicycle_step(q_d, v_mid, w_mid, period_s)
    out["error_m"] = np.hypot(out["q"][:, 0] - out["q_d"][:, 0], out["q"][:, 1] - out["q_d"][:, 1])
    return out
