"""What the designs need of the identified motor (``params.json`` of ``twr identify
motor``, output shaft), and the checks they make of it."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from twr.common.errors import UserError
from twr.identify.result import Identification
from twr.models.constants import TABLE_B1
from twr.models.motor import MotorParams, steady_feedforward


@dataclass(frozen=True)
class DriveMotor:
    """What the designs need of ``params.json`` (output shaft)."""

    K_T: float
    K_E: float
    R: float
    B_M: float
    J_M: float
    T_i: float
    supply_v: float
    k_s: float | None = None
    k_v: float | None = None
    k_a: float | None = None


def load_motor(path: Path) -> DriveMotor:
    """The identified motor from ``twr identify``'s params.json (read and checked by
    :meth:`twr.identify.Identification.load`)."""
    res = Identification.load(path)
    for k in ("K_T", "K_E", "B_M", "J_M", "T_i"):
        if res.params[k]["shaft"] != "output":
            raise UserError(f"{path}: {k} refers to the {res.params[k]['shaft']} shaft; the design needs "
                            "the output shaft's")
    R = res.resistance_ohm
    if R is None:
        raise UserError(f"{path}: not a params.json of `twr identify motor` (R (methods.drive.R_ohm): "
                        "identify it again with this twr)")
    m = DriveMotor(**{k: res.value(k) for k in ("K_T", "K_E", "B_M", "J_M", "T_i")}, R=float(R),
                   supply_v=res.supply_v, k_s=res.feedforward_value("k_s"),
                   k_v=res.feedforward_value("k_v"), k_a=res.feedforward_value("k_a"))
    bad = [k for k, v in asdict(m).items() if v is not None and not (math.isfinite(v) and v > 0)
           and k not in ("B_M", "T_i")]
    if bad:
        raise UserError(f"{path}: {', '.join(bad)} must be positive and finite to design with")
    return m


FEEDFORWARD_TOLERANCE = 0.10  # the feedforward fit and the motor's parameters agree this well


def motor_feedforward(m: DriveMotor) -> tuple[float, float, float]:
    """k_s [V], k_v [V·s/rad], k_a [V·s²/rad] of V = k_s·sgn ω + k_v·ω + k_a·ω' from the
    motor's parameters (output shaft): (C.1)-(C.3) at steady current."""
    return steady_feedforward(m.K_T, m.K_E, m.R, m.B_M, m.J_M, m.T_i)


def feedforward_disagreements(m: DriveMotor) -> list[str]:
    """Where params.json's feedforward block contradicts the motor parameters beside it
    (by more than :data:`FEEDFORWARD_TOLERANCE`): one line each."""
    out = []
    for name, fitted, derived, via in zip(("k_s", "k_v", "k_a"), (m.k_s, m.k_v, m.k_a),
                                          motor_feedforward(m),
                                          ("T_i·R/K_T", "K_E + R·B_M/K_T", "R·J_M/K_T")):
        if fitted is not None and abs(fitted / derived - 1) > FEEDFORWARD_TOLERANCE:
            out.append(f"the feedforward block's {name} = {fitted:.4g} disagrees with the motor's "
                       f"{via} = {derived:.4g} ({100 * (fitted / derived - 1):+.0f} %); the design "
                       "follows the motor parameters: identify the motor again or fix params.json")
    return out


def motor_limit_torque(m: DriveMotor) -> float:
    """The two motors' stall torque at the supply [N·m]: what u saturates at."""
    return 2 * m.K_T * m.supply_v / m.R




def plant_motor(m: DriveMotor) -> MotorParams:
    """The simulator's motor for a design's simulation: the identified constants, the
    datasheet's inductance (Table B.1), no Coulomb or quadratic friction (the designs leave
    them to the firmware's feed-forward)."""
    return MotorParams(K_T=m.K_T, K_E=m.K_E, R=m.R, L=TABLE_B1.inductance_h, B_M=m.B_M, J_M=m.J_M,
                       T_c=0.0, C_M=0.0, supply_v=m.supply_v)
