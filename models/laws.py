"""The robots' control laws, as the firmware runs them: the pendulum's state-feedback SMC
(5.29)/(5.41), its static output feedback SMC on a slope (6.49), the differential-drive
robot's tracking SMC (4.41) and PID baseline, the wheel-speed PID of Table 4.1 on its
feed-forward, and the firmware's torque-to-duty inversion of (C.1), (C.5).

Each is the C of ``firmware/core/twr_laws.c``, compiled for the host (``twr.firmware._host``)
and called with the gains and state; single precision, as on the boards.  A law keeps no
state of its own: what a controller integrates (the PIDs' integrals, the last
measurement) is passed in and handed back, so the simulator's firmware and ``twr design``
call the same functions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from twr.firmware._host import ffi, lib
from .drive import TwmrParams
from .motor import MotorParams
from .pendulum import TwipParams

# ---------------------------------------------------------------- the pendulum

SECTION_5_5_DELTA = (6.9, 2.2, 13.7)  # the sliding surface (5.36)
SECTION_5_5_RHO = 5.0                 # the reaching gain
# the numbers Section 5.5 prints: the linear model (5.34) and the law's form (5.41)
PRINTED_5_34 = {"A23": -137.0893, "A43": 219.2744, "B2": 307.7729, "B4": -400.4251}
PRINTED_5_41 = {"scale": 0.0025, "omega2": 6.9, "omega3": 288.4607, "omega4": 8.3966,
                "beta_gain": 400.4251, "gamma_gain": 3.2, "rho": 5.0}


def law_5_41(model: dict, delta, rho: float) -> dict:
    """(5.29) in the form (5.41) on ``model`` (:func:`twr.models.pendulum.twip_model`):
    u = scale·{omega2·ω2 + omega3·ω3 + omega4·ω4 + [beta_gain·β + gamma_gain·γ + ρ]·σ/|σ|}."""
    n1, n2, n3, n4 = model["n"]
    d1, d2, d3 = delta
    det, c, B2 = model["det"], model["c"], model["B2"]
    return {"scale": -1.0 / B2, "omega2": d1, "omega3": n3 * n4 / det + n3 / (n2 + n4) * d2,
            "omega4": d3 - c * d1, "beta_gain": abs(B2), "gamma_gain": abs(d2) + 1.0, "rho": rho}


def _floats(values) -> object:
    """A C float array of ``values`` (a numpy array or a sequence)."""
    return ffi.new("float[]", values.tolist() if isinstance(values, np.ndarray) else list(values))


def _array(c) -> np.ndarray:
    """A C float array as float64 numpy."""
    return np.frombuffer(ffi.buffer(c), np.float32).astype(float)


# the gains' and the motor's C structs, built once per (frozen) value: a control task calls
# its law every 10 ms with the same ones
@lru_cache(maxsize=64)
def c_motor(m: MotorParams):
    """The motor as the firmware holds it (``twr_motor_params_t *``)."""
    return ffi.new("twr_motor_params_t *", {"K_T": m.K_T, "K_E": m.K_E, "R": m.R, "B_M": m.B_M, "T_c": m.T_c,
                                      "C_M": m.C_M, "supply_v": m.supply_v})


@lru_cache(maxsize=64)
def _twip_smc_gains(n: tuple, delta1: float, delta2: float, delta3: float, rho: float, eps: float):
    return ffi.new("twr_twip_smc_t *", {"n": list(n), "delta1": delta1, "delta2": delta2, "delta3": delta3,
                                         "rho": rho, "eps": eps})


@lru_cache(maxsize=64)
def _twmr_smc_gains(p: TwmrParams):
    return ffi.new("twr_twmr_smc_t *", {"K1": p.K1, "K2": p.K2, "rho": p.rho, "delta": p.delta})


@lru_cache(maxsize=64)
def _wheel_pid_gains(p: TwmrParams):
    return ffi.new("twr_wheel_pid_t *", {"kp": p.kp, "ki": p.ki, "kd": p.kd, "pwm_full": p.pwm_full})


@dataclass
class TwipSmc:
    """State-feedback SMC (5.18), (5.29) for x_d = 0, with a boundary layer ``eps``
    (``twr_twip_smc``)."""

    params: TwipParams
    delta1: float = SECTION_5_5_DELTA[0]
    delta2: float = SECTION_5_5_DELTA[1]
    delta3: float = SECTION_5_5_DELTA[2]
    rho: float = SECTION_5_5_RHO
    eps: float = 0.05  # σ/(|σ|+eps) replaces sgn(σ) against chattering (Remark 4.6 applied here)

    @property
    def c_gains(self):
        """The gains as the firmware holds them (``twr_twip_smc_t *``)."""
        return _twip_smc_gains(self.params.n, self.delta1, self.delta2, self.delta3, self.rho, self.eps)

    def __call__(self, x: np.ndarray) -> tuple[float, float]:
        """(u [N·m] total wheel torque, σ) for state x = [Ψ_W, Ψ̇_W, θ_p, θ̇_p]."""
        sigma = ffi.new("float *")
        u = lib.twr_twip_smc(self.c_gains, _floats(x), sigma)
        return u, sigma[0]


def sofc_transform(B, K1: float, K2: float) -> np.ndarray:
    """T of (6.12), (6.56) for the input matrix B: its first row annihilates B, its last is
    [K1, K2, 0, 1]."""
    return np.array([[0, 0, -1, B[2] / B[3]], [1, 0, 0, 0], [0, 1, 0, 0], [K1, K2, 0, 1]], float)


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

    def __post_init__(self) -> None:
        self._g = ffi.new("twr_twip_sofc_t *")
        if lib.twr_twip_sofc_init(self._g, _floats(np.ravel(self.A)), _floats(self.B), _floats(self.E),
                                  self.K1, self.K2, self.L_zeta, self.L_xi, self.delta, self.rho,
                                  self.eps, self.x2d):
            raise ValueError("the model makes T (6.12) or Ĉ2 (6.14) singular")
        self.gcb, self.gce = self._g.gcb, self._g.gce
        self.constant_gain = self._g.constant_gain

    @property
    def T(self) -> np.ndarray:
        """T of (6.12), (6.56) (:func:`sofc_transform`)."""
        return sofc_transform(self.B, self.K1, self.K2)

    def regular_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T A T⁻¹, T B, T E) of (6.15)-(6.16), printed in (6.57)."""
        t = self.T
        t_inv = np.linalg.inv(t)
        return t @ self.A @ t_inv, t @ self.B, t @ self.E

    @property
    def c_gains(self):
        """The law's constants as the firmware holds them (``twr_twip_sofc_t *``)."""
        return self._g

    def __call__(self, y: np.ndarray) -> tuple[float, float]:
        """(u [N·m] total wheel torque, σ) for outputs y = [Ω_W, θ_p, θ̇_p] (``twr_twip_sofc``)."""
        sigma = ffi.new("float *")
        u = lib.twr_twip_sofc(self._g, _floats(y), sigma)
        return u, sigma[0]


def torque_to_duty(u_total: float, rel_speed: float, motor: MotorParams,
                   compensate_friction: bool = False) -> float:
    """Firmware's inversion of (C.1), (C.5) at steady current: duty for half of ``u_total``.

    ``compensate_friction``: each motor also supplies its Coulomb torque ``T_c`` (C.12, the
    k_s of ``twr identify``) in the direction it turns, or at rest in the direction asked
    for.  Without it the pendulum's small corrections vanish in the dead band and it
    limit-cycles by ±0.015 rad even on the true state (#14)."""
    return lib.twr_torque_to_duty(u_total, rel_speed, c_motor(motor), int(compensate_friction))


def on_true_state(plant, law, steps: int, every: int = 10, h: float = 1e-3,
                  compensate_friction: bool = False):
    """The pendulum's control task fed the true state: every ``every`` steps of ``h`` the
    ``law`` (x -> u, the wheels' total torque [N·m]) and the duty that realises it
    (:func:`torque_to_duty`), held on both motors until the next task.  Yields (k, u,
    duty) before ``plant``'s step k, so the caller reads the state it acts on and may stop
    early (the plant: :class:`twr.models.pendulum.Twip`)."""
    u = duty = 0.0
    for k in range(steps):
        x = plant.x
        if k % every == 0:
            u = float(law(x.copy()))
            duty = torque_to_duty(u, x[1] - x[3], plant.motor_params, compensate_friction)
        yield k, u, duty
        plant.step((duty, duty), h)


# ---------------------------------------------------------------- the twmr

def uncertainty_bounds(qe: np.ndarray, v_d: float, w_d: float) -> tuple[float, float]:
    """ϖ of (4.55) bounding ‖Φ‖ and γ of (4.56) bounding ‖Ψ‖."""
    varpi, gamma = ffi.new("float *"), ffi.new("float *")
    lib.twr_uncertainty_bounds(_floats(qe), v_d, w_d, varpi, gamma)
    return varpi[0], gamma[0]


def twmr_smc(q: np.ndarray, q_d: np.ndarray, v_d: float, w_d: float, p: TwmrParams):
    """Tracking SMC (4.41); returns (u = [v, ω], q_e, σ)."""
    g = _twmr_smc_gains(p)
    u, qe, sigma = ffi.new("float[2]"), ffi.new("float[3]"), ffi.new("float[2]")
    lib.twr_twmr_smc(g, _floats(q), _floats(q_d), v_d, w_d, u, qe, sigma)
    return _array(u), _array(qe), _array(sigma)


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


@lru_cache(maxsize=16)
def _twmr_pid_gains(g: TwmrPidGains):
    return ffi.new("twr_twmr_pid_t *", {"kx": g.kx, "ky": g.ky, "kth": g.kth, "ki": g.ki})


def twmr_pid(q: np.ndarray, q_d: np.ndarray, v_d: float, w_d: float, dt: float,
             integral: np.ndarray, g: TwmrPidGains = TwmrPidGains()
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u = [v, ω], q_e, the posture errors' integral after this step)."""
    gains = _twmr_pid_gains(g)
    integ, u, qe = _floats(integral), ffi.new("float[2]"), ffi.new("float[3]")
    lib.twr_twmr_pid(gains, _floats(q), _floats(q_d), v_d, w_d, dt, integ, u, qe)
    return _array(u), _array(qe), _array(integ)


def wheel_pid(ref: float, omega: float, prev_omega: float | None, integral: float, dt: float,
              p: TwmrParams, m: MotorParams) -> tuple[float, float]:
    """Wheel-speed PID (Table 4.1) on top of the motor model's feed-forward duty: (duty,
    the error's integral after this step).

    The PID output is in 12-bit PWM counts (the Due's ``analogWriteResolution(12)``) per
    rad/s of error; the feed-forward (C.5 at steady state against the C.12 friction)
    carries the bulk of the duty.  ``prev_omega``: the last call's measurement (None on
    the first), for the derivative on the measurement: a step in the reference gives no kick."""
    g = _wheel_pid_gains(p)
    integ = ffi.new("float *", integral)
    prev = ffi.NULL if prev_omega is None else ffi.new("float *", prev_omega)
    duty = lib.twr_wheel_pid(g, c_motor(m), ref, omega, prev, integ, dt)
    return duty, integ[0]
