"""The 12 V brushed DC motor of Appendix C with its 30:1 gearbox, PWM bridge and encoder.

Every parameter refers to the **output shaft** of the gearbox (thesis Table B.1 and
Appendix C.2.2), the shaft the wheel sits on and the encoder is counted against.

Model (thesis eq. C.4, C.5 with the load torque of C.12)::

    J_M dω/dt = K_T i − B_M ω − sgn(ω)(T_c + C_M ω²) − T_load
    L_M di/dt = V − R_M i − K_E ω
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .constants import APPENDIX_C, COUNTS_PER_REV, SUPPLY_V, TABLE_B1


@dataclass(frozen=True)
class MotorParams:
    """Motor parameters on the output shaft, SI units."""

    K_T: float = APPENDIX_C.K_T          # torque constant [N·m/A], output shaft
    K_E: float = APPENDIX_C.K_E          # back-EMF constant [V·s/rad], output shaft
    R: float = TABLE_B1.resistance_ohm   # armature resistance [Ω]
    L: float = TABLE_B1.inductance_h     # armature inductance [H]
    B_M: float = APPENDIX_C.B_M          # viscous friction [N·m·s/rad], output shaft (C.12)
    J_M: float = APPENDIX_C.J_M          # inertia [kg·m²], output shaft, wheel included (C.15)
    # Coulomb (intrinsic) friction torque [N·m], output shaft: a round value below the
    # thesis's T_i, 0.03144 in (C.12) and 0.0328 in (C.11), not a thesis number
    T_c: float = 0.028
    C_M: float = APPENDIX_C.C_M          # quadratic friction term [N·m·s²/rad²], output shaft (C.12)
    supply_v: float = SUPPLY_V           # H-bridge supply [V]

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def no_load_speed(self, duty: float = 1.0) -> float:
        """Steady speed [rad/s] at ``duty`` with no load, from C.4 = 0 and averaged C.5."""
        v = duty * self.supply_v
        # K_T (V - K_E w)/R = B w + T_c + C w²  ->  C w² + (B + K_T K_E / R) w + T_c - K_T V / R = 0
        a, b, c = self.C_M, self.B_M + self.K_T * self.K_E / self.R, self.T_c - self.K_T * v / self.R
        if c >= 0:
            return 0.0
        if abs(a) < 1e-15:
            return -c / b
        return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)

    def friction_torque(self, omega: float) -> float:
        """Load torque of (C.12) at speed ``omega`` [rad/s]: viscous, Coulomb and quadratic [N·m]."""
        if omega == 0.0:
            return 0.0
        return self.B_M * omega + math.copysign(self.T_c + self.C_M * omega * omega, omega)

    def with_(self, **changes) -> "MotorParams":
        return replace(self, **changes)


@dataclass
class Motor:
    """Motor state integrated with the exact exponential of the electrical pole (L/R ≈ 0.5 ms).

    ``pwm_hz`` > 0 resolves the bridge's on/off phases (current ripple is real at 490 Hz);
    ``pwm_hz`` = 0 applies the average voltage (fast path for whole robots).
    ``decay``: what the H-bridge does at duty 0 (the PWM off phase is always slow decay) —
    ``slow``: both low sides on, the winding shorted (the motor brakes through R);
    ``coast``: the driver disabled, every switch open (an L298 with EN low): the current
    dies through the body diodes against the supply and the shaft coasts on friction alone.
    """

    params: MotorParams = field(default_factory=MotorParams)
    pwm_hz: float = 0.0
    decay: str = "slow"
    theta: float = 0.0   # output shaft angle [rad]
    omega: float = 0.0   # output shaft speed [rad/s]
    current: float = 0.0  # armature current [A]
    charge: float = 0.0   # ∫ current dt [C]: the firmware averages the current over a sample
    _pwm_phase: float = 0.0

    def step(self, duty: float, dt: float, load_torque: float = 0.0) -> None:
        """Advance by ``dt`` seconds at PWM ``duty`` (−1…1) against ``load_torque`` [N·m]."""
        duty = max(-1.0, min(1.0, duty))
        if duty == 0.0 and self.decay == "coast":
            self._coast(dt, load_torque)
            return
        if self.pwm_hz <= 0:
            self._advance(duty * self.params.supply_v, dt, load_torque)
            return
        period = 1.0 / self.pwm_hz
        v_on = math.copysign(self.params.supply_v, duty)
        on = abs(duty) * period
        remaining = dt
        while remaining > 1e-12:
            phase = self._pwm_phase
            if phase < on:  # high side conducting
                seg, v = min(on - phase, remaining), v_on
            else:  # both low sides on: the winding is shorted (slow decay)
                seg, v = min(period - phase, remaining), 0.0
            seg = min(seg, 2e-4)  # keep the mechanical Euler step small
            self._advance(v, seg, load_torque)
            remaining -= seg
            self._pwm_phase = (phase + seg) % period

    def _coast(self, dt: float, load: float) -> None:
        """Every switch open: a current still flowing returns through the body diodes
        against the supply until it reaches zero; then none flows and the shaft coasts."""
        if self.current != 0.0:
            p = self.params
            v = -math.copysign(p.supply_v, self.current)
            i_ss = (v - p.K_E * self.omega) / p.R
            k = p.R / p.L
            # time for the current to reach zero under the diode voltage
            ratio = (0.0 - i_ss) / (self.current - i_ss)
            t_zero = -math.log(ratio) / k if 0.0 < ratio < 1.0 else dt
            if t_zero < dt:
                self._advance(v, t_zero, load)
                self.current = 0.0
                dt -= t_zero
            else:
                self._advance(v, dt, load)
                return
        self._advance_open(dt, load)

    def _advance_open(self, dt: float, load: float) -> None:
        """No current: friction (and the load) alone."""
        p = self.params
        w = self.omega
        if w == 0.0:
            return
        w_new = w + dt * (-load - p.friction_torque(w)) / p.J_M
        if (w_new > 0) != (w > 0):
            w_new = 0.0
        self.theta += 0.5 * (w + w_new) * dt
        self.omega = w_new

    def electrical_step(self, v: float, dt: float) -> None:
        """Armature current after ``dt`` at voltage ``v``: exact solution of C.5 with ω frozen."""
        p = self.params
        i_ss = (v - p.K_E * self.omega) / p.R
        self.current = i_ss + (self.current - i_ss) * math.exp(-dt * p.R / p.L)

    def _advance(self, v: float, dt: float, load: float) -> None:
        p = self.params
        i_before = self.current
        self.electrical_step(v, dt)
        i_mean = 0.5 * (i_before + self.current)  # the same current for torque and for charge
        self.charge += i_mean * dt
        applied = p.K_T * i_mean - load
        w = self.omega
        if w == 0.0:
            if abs(applied) <= p.T_c:  # stiction: stays put
                return
            net = applied - math.copysign(p.T_c, applied)
        else:
            net = applied - p.friction_torque(w)
        w_new = w + dt * net / p.J_M
        if w != 0.0 and (w_new > 0) != (w > 0) and abs(applied - p.B_M * w) <= p.T_c:
            w_new = 0.0  # friction cannot reverse the motion
        self.theta += 0.5 * (w + w_new) * dt
        self.omega = w_new

    @property
    def count(self) -> int:
        """Quadrature encoder count (quantised angle, 1920 per output revolution)."""
        return math.floor(self.theta / (2 * math.pi) * COUNTS_PER_REV)


def steady_feedforward(K_T: float, K_E: float, R: float, B_M: float, J_M: float,
                       T_i: float) -> tuple[float, float, float]:
    """k_s [V], k_v [V·s/rad], k_a [V·s²/rad] of V = k_s·sgn ω + k_v·ω + k_a·ω' from the
    motor's parameters (output shaft): (C.1)-(C.3) at steady current (L di/dt = 0)."""
    return T_i * R / K_T, K_E + R * B_M / K_T, R * J_M / K_T
