"""What the designs need of the identified motor (``params.json`` of ``twr identify
motor``, output shaft), and the checks they make of it."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from twr.common.errors import UserError
from twr.identify.result import Identification
from twr.models.constants import G, TABLE_B1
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


# What a small robot's gearmotor can be, to catch a unit read as SI (J_M in g·cm², K_T in
# mN·m/A): the two motors' stall force at the wheel against the robot's weight (the
# thesis's pendulum: 1.45; a robot that cannot move itself, or one a thousand times
# over-powered, is a typing error), and the mechanical time constant J_M·R/(K_T·K_E)
# (the thesis's motor: 71 ms; small gearmotors span milliseconds to a second or two).
STALL_FORCE_PER_WEIGHT = (0.05, 100.0)
MECHANICAL_TAU_S = (1e-3, 5.0)


def implausible(m: DriveMotor, mass_kg: float, wheel_radius_m: float) -> str | None:
    """One line naming the parameter that cannot be this robot's, or None.  K_T is judged
    first, by the stall force against the robot's weight (the robot file's mass and wheel
    radius), then J_M by the time constant, in which K_E (fitted from speeds) and R are
    the trusted factors."""
    force = 2 * m.K_T * m.supply_v / m.R / wheel_radius_m
    ratio = force / (mass_kg * G)
    lo, hi = STALL_FORCE_PER_WEIGHT
    if not lo <= ratio <= hi:
        return (f"K_T = {m.K_T:.4g} N·m/A gives two motors a stall force of {force:.4g} N at the "
                f"{wheel_radius_m:g} m wheels, {ratio:.3g}× the {mass_kg:g} kg robot's weight (a "
                f"robot's is {lo:g}-{hi:g}×): check K_T's unit in params.json (N·m/A, output shaft) "
                "and the robot's mass and wheel radius")
    tau = m.J_M * m.R / (m.K_T * m.K_E)
    lo, hi = MECHANICAL_TAU_S
    if not lo <= tau <= hi:
        return (f"J_M = {m.J_M:.4g} kg·m² gives the motor a mechanical time constant J_M·R/(K_T·K_E) "
                f"of {tau:.3g} s, where a small gearmotor's is {lo * 1e3:g} ms to {hi:g} s: check J_M's "
                "unit in params.json (kg·m², output shaft, wheel included)")
    return None


def check_plausible(m: DriveMotor, mass_kg: float, wheel_radius_m: float, path) -> None:
    """A UserError naming the file and the implausible parameter (:func:`implausible`)."""
    why = implausible(m, mass_kg, wheel_radius_m)
    if why:
        raise UserError(f"{path}: {why}")


def check_plausible_on(robot, m: DriveMotor, path) -> None:
    """:func:`check_plausible` for a pendulum's robot file (its body and both wheels)."""
    check_plausible(m, robot.M_B + 2 * robot.M_W, robot.R, path)


FEEDFORWARD_TOLERANCE = 0.10  # the feedforward fit and the motor's parameters agree this well


def motor_feedforward(m: DriveMotor) -> tuple[float, float, float]:
    """k_s [V], k_v [V·s/rad], k_a [V·s²/rad] of V = k_s·sgn ω + k_v·ω + k_a·ω' from the
    motor's parameters (output shaft): (C.1)-(C.3) at steady current."""
    return steady_feedforward(m.K_T, m.K_E, m.R, m.B_M, m.J_M, m.T_i)


def feedforward_disagreements(m: DriveMotor, follows: str = "the motor parameters") -> list[str]:
    """Where params.json's feedforward block contradicts the motor parameters beside it
    (by more than :data:`FEEDFORWARD_TOLERANCE`): one line each; ``follows`` says which of
    the two the design uses."""
    out = []
    for name, fitted, derived, via in zip(("k_s", "k_v", "k_a"), (m.k_s, m.k_v, m.k_a),
                                          motor_feedforward(m),
                                          ("T_i·R/K_T", "K_E + R·B_M/K_T", "R·J_M/K_T")):
        if fitted is not None and abs(fitted / derived - 1) > FEEDFORWARD_TOLERANCE:
            out.append(f"the feedforward block's {name} = {fitted:.4g} disagrees with the motor's "
                       f"{via} = {derived:.4g} ({100 * (fitted / derived - 1):+.0f} %); the design "
                       f"follows {follows}: identify the motor again or fix params.json")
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
