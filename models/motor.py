"""The 12 V brushed DC motor of Appendix C with its 30:1 gearbox, PWM bridge and encoder.

Every parameter refers to the **output shaft** of the gearbox (thesis Table B.1 and
Appendix C.2.2), the shaft the wheel sits on and the encoder is counted against.

Model (thesis eq. C.4, C.5 with the load torque of C.12)::

    J_M dω/dt = K_T i − B_M ω − sgn(ω)(T_c + C_M ω²) − T_load
    L_M di/dt = V − R_M i − K_E ω
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .constants import APPENDIX_C, SUPPLY_V, TABLE_B1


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


def steady_feedforward(K_T: float, K_E: float, R: float, B_M: float, J_M: float,
                       T_i: float) -> tuple[float, float, float]:
    """k_s [V], k_v [V·s/rad], k_a [V·s²/rad] of V = k_s·sgn ω + k_v·ω + k_a·ω' from the
    motor's parameters (output shaft): (C.1)-(C.3) at steady current (L di/dt = 0)."""
    return T_i * R / K_T, K_E + R * B_M / K_T, R * J_M / K_T
