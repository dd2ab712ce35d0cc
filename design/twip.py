"""The pendulum's controller (``twr design twip``): its linearised model (5.6)–(5.8) from
the robot's parameters (Table 5.1 by default, :func:`twr.models.pendulum.twip_model`), the
regular form (5.14)–(5.15), the sliding surface (5.18) from chosen reduced-order poles (the
roots of (5.23)), the coefficients of the law (5.29) in the form (5.41), and an LQR on the
same model beside it; both simulated on the simulator's plant (6.1) driven through the
identified motor from 0.4363 rad.

Torques are the two wheels' total [N·m]; the motor parameters refer to the output shaft.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from twr.common.errors import UserError
from twr.models.laws import (PRINTED_5_34, PRINTED_5_41, SECTION_5_5_DELTA, SECTION_5_5_RHO, TwipSmc, law_5_41,
                             on_true_state)
from twr.models.pendulum import GROUND_RAD, THESIS_X0_PITCH, Twip, TwipParams, twip_model

from .result import Design, gains_fields
from .motor import FEEDFORWARD_TOLERANCE, DriveMotor, motor_limit_torque, plant_motor

# the robot file's fields (``--robot``): the pendulum's parameters of Table 5.1
TwipRobot = TwipParams
ROBOT_FILE_FIELDS = ("body_mass_kg", "wheel_mass_kg", "wheel_radius_m", "cog_height_m",
                     "wheel_inertia_kgm2", "body_pitch_inertia_kgm2", "gravity_mps2")
FRICTION_FIELDS = ("body_friction_nms", "rolling_friction_nms")  # Chapter 6's c_b, c_r
X0_PITCH = THESIS_X0_PITCH
# the thesis's design (Section 5.5): δ of (5.36) and ρ, and the numbers it prints
THESIS_DELTA = SECTION_5_5_DELTA
THESIS_RHO = SECTION_5_5_RHO
THESIS_A = {"A12": 1.0, "A23": PRINTED_5_34["A23"], "A34": 1.0, "A43": PRINTED_5_34["A43"]}
THESIS_B = {"B2": PRINTED_5_34["B2"], "B4": PRINTED_5_34["B4"]}
THESIS_FU2 = {"f2": -153.7336, "f4": 154.0393}
THESIS_REGULAR = {"c": 5.3034 / 6.9, "n3_over_n24": 31.4484, "A43": 219.2744, "B2": -400.4251}
THESIS_LAW = PRINTED_5_41


def load_robot(path: Path | None) -> TwipRobot:
    """A robot file (TOML or JSON, fields of :class:`TwipRobot`, optionally under [robot]);
    None: Table 5.1."""
    return load_robot_fields(path)[0]


def load_robot_fields(path: Path | None, default: TwipRobot | None = None,
                      friction: bool = False) -> tuple[TwipRobot, frozenset]:
    """:func:`load_robot` and the names of the fields the file gave; ``default``: the robot
    the file's fields change (Table 5.1); ``friction``: the file may give Chapter 6's c_b and
    c_r too (``body_friction_nms``, ``rolling_friction_nms``, zero or more)."""
    base = default if default is not None else TwipRobot()
    if path is None:
        return base, frozenset()
    if not path.exists():
        raise UserError(f"{path}: no such robot file")
    try:
        if path.suffix.lower() == ".json":
            doc = json.loads(path.read_text())
        else:
            try:
                import tomllib
            except ModuleNotFoundError:  # Python 3.10
                import tomli as tomllib
            doc = tomllib.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise UserError(f"{path}: not a TOML or JSON robot file ({e})") from None
    doc = doc.get("robot", doc) if isinstance(doc, dict) else doc
    if not isinstance(doc, dict):
        raise UserError(f"{path}: a robot file is a table of fields such as body_mass_kg = 1.008")
    known = set(ROBOT_FILE_FIELDS) | (set(FRICTION_FIELDS) if friction else set())
    unknown = set(doc) - known
    if unknown:
        raise UserError(f"{path}: unknown field(s) {', '.join(sorted(unknown))}; "
                        f"known: {', '.join(sorted(known))}")
    for k, v in doc.items():
        bad = not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v)
        if bad or v < 0 or (v == 0 and k not in FRICTION_FIELDS):
            raise UserError(f"{path}: {k} = {v!r}: give a positive number in the unit its name says")
    return replace(base, **{k: float(v) for k, v in doc.items()}), frozenset(doc)


# ---------------------------------------------------------------- the pendulum

def thesis_poles() -> np.ndarray:
    """The reduced-order poles the thesis's δ = (6.9, 2.2, 13.7) place with its own numbers
    ((5.37): n3/(n2+n4) = 31.4484, c·δ1 = 5.3034): the roots of (5.23)."""
    d1, d2, d3 = THESIS_DELTA
    k, c = THESIS_REGULAR["n3_over_n24"], THESIS_REGULAR["c"]
    return np.roots([1.0, d3 - c * d1, k * d2, k * d1])


def surface_from_poles(model: dict, poles) -> tuple[float, float, float]:
    """δ1, δ2, δ3 of (5.18) that give the sliding motion (5.21) the ``poles``; refuses
    poles that are not stable or not in conjugate pairs, and checks (5.22)."""
    poles = np.asarray(poles, complex)
    if len(poles) != 3:
        raise UserError("give three reduced-order poles (the sliding motion is third order), "
                        f"not {len(poles)}")
    if np.any(poles.real >= 0):
        bad = ", ".join(_fmt_pole(p) for p in poles if p.real >= 0)
        raise UserError(f"pole(s) {bad} are not in the left half-plane: the sliding motion would be "
                        "unstable; give poles with negative real parts, e.g. --poles -4,-5,-6")
    coeffs = np.poly(poles)
    if np.abs(coeffs.imag).max() > 1e-9 * max(1.0, np.abs(coeffs).max()):
        raise UserError("complex poles come in conjugate pairs: give a±bj and a∓bj")
    a2, a1, a0 = coeffs.real[1:]
    k, c = model["n3_over_n24"], model["c"]
    d1, d2 = a0 / k, a1 / k
    d3 = a2 + c * d1
    # (5.22), which the Routh-Hurwitz array of (5.23) gives
    if not (d1 > 0 and d3 > c * d1 and d2 > d1 / (d3 - c * d1)):
        raise UserError("these poles break (5.22) (δ1 > 0, δ3 > c·δ1, δ2 > δ1/(δ3 − c·δ1)); pick others")
    return float(d1), float(d2), float(d3)


def _fmt_pole(p: complex) -> str:
    return f"{p.real:.4g}" if abs(p.imag) < 1e-12 else f"{p.real:.4g}{p.imag:+.4g}j"


def lqr(model: dict, m: DriveMotor, period_s: float = 0.01) -> dict:
    """Discrete LQR on (5.7) held over the control period (zero-order hold), with Bryson's
    weights: 1 rad of wheel angle, 5 rad/s of wheel speed, 0.05 rad of pitch, 1 rad/s of
    pitch rate, the motors' stall torque."""
    from scipy.linalg import solve_discrete_are
    from scipy.signal import cont2discrete

    A, B = model["A"], model["B"].reshape(4, 1)
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), period_s, method="zoh")
    Q = np.diag([1 / 1.0 ** 2, 1 / 5.0 ** 2, 1 / 0.05 ** 2, 1 / 1.0 ** 2])
    Rw = np.array([[1 / motor_limit_torque(m) ** 2]])
    P = solve_discrete_are(Ad, Bd, Q, Rw)
    K = np.linalg.solve(Rw + Bd.T @ P @ Bd, Bd.T @ P @ Ad).ravel()
    poles_z = np.linalg.eigvals(Ad - Bd @ K.reshape(1, 4))
    poles = np.log(poles_z.astype(complex)) / period_s  # as continuous-time poles
    return {"K": K.tolist(), "poles": [_fmt_pole(p) for p in poles], "period_s": period_s,
            "weights": "Bryson: Ψ 1 rad, Ψ̇ 5 rad/s, θ 0.05 rad, θ̇ 1 rad/s, u the stall torque; "
                       "discrete, zero-order hold over the control period"}


def simulate_twip(robot: TwipRobot, m: DriveMotor, controller, seconds: float = 5.0,
                  x0=(0.0, 0.0, X0_PITCH, 0.0), period: float = 0.01, h: float = 1e-3) -> dict:
    """The simulator's plant (:class:`twr.models.pendulum.Twip`, (6.1) on flat ground) with
    the identified motor (:func:`~twr.design.motor.plant_motor`) under ``controller``
    (x -> u, the wheels' total torque [N·m]) every ``period``, realised as the firmware
    does (:func:`twr.models.laws.on_true_state`): the duty that gives u at steady current,
    saturated at the supply."""
    plant = Twip(robot, plant_motor(m), x0=x0)
    ts, pitch, torque, states = [], [], [], []
    steps = int(round(seconds / h)) + 1
    sat = 0
    peak = 0.0
    for k, u, duty in on_true_state(plant, controller, steps, int(round(period / h)), h):
        peak = max(peak, abs(u))
        sat += abs(duty) >= 1.0  # the duty the law asked for is beyond the supply
        ts.append(k * h)
        pitch.append(float(plant.x[2]))
        states.append(plant.x.tolist())
        torque.append(plant.torque)  # realised over the step that ended at ts[k]
        if abs(plant.x[2]) >= GROUND_RAD:  # on the floor
            break
    pitch_a = np.array(pitch)
    after = pitch_a[np.array(ts) >= min(3.0, seconds) - 1e-9]
    return {"t": ts, "pitch": pitch, "torque": torque, "x": states,
            "fell": bool(abs(pitch_a).max() >= GROUND_RAD),
            "pitch_at_end": float(pitch_a[-1]),
            "max_pitch_after_3s": float(np.abs(after).max()) if len(after) else None,
            "saturated_fraction": sat / steps, "peak_demand_nm": peak,
            "stall_torque_nm": motor_limit_torque(m)}


def smc_law(robot: TwipRobot, delta, rho: float, eps: float = 0.05):
    """x -> u of (5.29) for x_d = 0 with the bounds (5.35) and a boundary layer ``eps``: the
    firmware's law (:class:`twr.models.laws.TwipSmc`)."""
    law = TwipSmc(robot, *delta, rho=rho, eps=eps)
    return lambda x: law(x)[0]


# Well damped: the thesis's own δ place a lightly damped pair at −2.09 ± 6.87j (ζ ≈ 0.29)
DEFAULT_POLES = (-3.0, -4.0, -5.0)


def design_twip(robot: TwipRobot, motor: DriveMotor, poles="default", rho: float = THESIS_RHO,
                warnings: list[str] | tuple = ()) -> Design:
    """``poles``: three reduced-order poles, "default" (:data:`DEFAULT_POLES`) or "thesis"
    (those of the thesis's δ, :func:`thesis_poles`); ``warnings``: what the caller found
    (the robot file against the motor), reported first."""
    model = twip_model(robot)
    if isinstance(poles, str):
        if poles not in ("default", "thesis"):
            raise UserError(f"--poles {poles}: give three poles, 'default' or 'thesis'")
        poles = thesis_poles() if poles == "thesis" else np.array(DEFAULT_POLES, complex)
    poles = np.asarray(poles, complex)
    delta = surface_from_poles(model, poles)
    law = law_5_41(model, delta, rho)
    lq = lqr(model, motor)
    sim_smc = simulate_twip(robot, motor, smc_law(robot, delta, rho))
    K = np.array(lq["K"])
    sim_lqr = simulate_twip(robot, motor, lambda x: -float(K @ x))
    A, B, fu = model["A"], model["B"], model["f_u2"]
    mine = {"A23": A[1, 2], "A43": A[3, 2], "B2": B[1], "B4": B[3], "f2": fu[1], "f4": fu[3]}
    thesis = {"A23": THESIS_A["A23"], "A43": THESIS_A["A43"], **THESIS_B, **THESIS_FU2}
    doc = {
        "robot": asdict(robot), "n": list(model["n"]),
        "model": {"A": A.tolist(), "B": B.tolist(), "f_u2": fu.tolist(),
                  "compare_5_34": {k: {"here": float(mine[k]), "thesis": thesis[k],
                                       "difference_pct": 100 * (float(mine[k]) / thesis[k] - 1)}
                                   for k in mine}},
        "regular_form": {"Tr": model["Tr"].tolist(), "A_bar": model["A_bar"].tolist(),
                         "B_bar": model["B_bar"].tolist(), "c": model["c"],
                         "n3_over_n2_plus_n4": model["n3_over_n24"]},
        "poles": [_fmt_pole(p) for p in poles],
        "surface": {"delta1": delta[0], "delta2": delta[1], "delta3": delta[2]},
        "law_5_41": {k: {"here": float(v), "thesis": THESIS_LAW[k]} for k, v in law.items()},
        "lqr": lq,
        "simulation": {"smc": _sim_summary(sim_smc), "lqr": _sim_summary(sim_lqr)},
        "gains": gains_fields("twip_smc", delta1=delta[0], delta2=delta[1], delta3=delta[2], rho=rho),
        "warnings": list(warnings), "failure": twip_failure(sim_smc),
        "reconcile_5_34": reconcile_5_34(),
    }
    return Design("twip", doc, {"smc": sim_smc, "lqr": sim_lqr})


def _sim_summary(sim: dict) -> dict:
    return {k: sim[k] for k in ("fell", "pitch_at_end", "max_pitch_after_3s", "saturated_fraction",
                                "peak_demand_nm", "stall_torque_nm")}


BALANCE_RAD = 0.05  # the bar a design's simulation must meet from 3 s on (as --upload judges)


def twip_failure(sim: dict) -> str | None:
    """Why the simulated pendulum did not balance (None when it did): the motors' torque
    when the law asked for more than they give, else the law itself."""
    peak = sim["max_pitch_after_3s"]
    if not sim["fell"] and peak is not None and peak <= BALANCE_RAD:
        return None
    what = ("fell before 3 s" if peak is None else
            f"{'fell' if sim['fell'] else 'did not settle'} (max |pitch| from 3 s {peak:.3f} rad, bound "
            f"{BALANCE_RAD:g})")
    if sim["saturated_fraction"] > 0.05 or sim["peak_demand_nm"] > sim["stall_torque_nm"]:
        return (f"the simulated pendulum {what}: the motors cannot deliver the torque the law needs "
                f"(peak demand {sim['peak_demand_nm']:.3g} N·m, the two motors' stall torque "
                f"2·K_T·V/R = {sim['stall_torque_nm']:.3g} N·m; saturated "
                f"{100 * sim['saturated_fraction']:.0f} % of the time): check K_T, R and the supply in "
                "params.json, or use stronger motors")
    return (f"the simulated pendulum {what} although the motors never saturated: choose slower "
            "--poles or another --rho")


def robot_with_motor(robot: TwipRobot, motor: DriveMotor, wheel_inertia_given: bool) -> tuple[TwipRobot, list[str]]:
    """The wheel's inertia in (5.2) is the identified J_M (output shaft, wheel included:
    Table 5.1's 0.001032 is (C.15)'s), unless the robot file sets it; a robot file that
    disagrees with the motor by more than 10 % is flagged."""
    if not wheel_inertia_given:
        return replace(robot, wheel_inertia_kgm2=motor.J_M), []
    ratio = robot.wheel_inertia_kgm2 / motor.J_M
    if abs(ratio - 1) > FEEDFORWARD_TOLERANCE:
        return robot, [f"the robot file's wheel_inertia_kgm2 = {robot.wheel_inertia_kgm2:.4g} disagrees with "
                       f"the motor's J_M = {motor.J_M:.4g} kg·m² ({100 * (ratio - 1):+.0f} %); the design "
                       "uses the robot file's: drop it from the file to use the identified J_M"]
    return robot, []


def reconcile_5_34() -> list[dict]:
    """Which single parameter of Table 5.1, changed alone, reproduces (5.34)'s six numbers,
    best first: the value and the RMS relative misfit left."""
    from scipy.optimize import least_squares

    base = TwipRobot()
    target = np.array([THESIS_A["A23"], THESIS_A["A43"], THESIS_B["B2"], THESIS_B["B4"],
                       THESIS_FU2["f2"], THESIS_FU2["f4"]])

    def numbers(r: TwipRobot) -> np.ndarray:
        m = twip_model(r)
        return np.array([m["A"][1, 2], m["A"][3, 2], m["B"][1], m["B"][3], m["f_u2"][1], m["f_u2"][3]])

    out = []
    for name in ROBOT_FILE_FIELDS:
        if name == "gravity_mps2":
            continue
        v0 = getattr(base, name)

        def res(x, name=name, v0=v0):
            return numbers(TwipRobot(**{**asdict(base), name: v0 * math.exp(x[0])})) / target - 1

        sol = least_squares(res, [0.0])
        out.append({"field": name, "table_5_1": v0, "value": v0 * math.exp(sol.x[0]),
                    "rms_misfit_pct": 100 * float(np.sqrt(np.mean(sol.fun ** 2)))})
    base_fit = 100 * float(np.sqrt(np.mean((numbers(base) / target - 1) ** 2)))
    out.sort(key=lambda r: r["rms_misfit_pct"])
    return [{"field": "(Table 5.1 as printed)", "table_5_1": None, "value": None,
             "rms_misfit_pct": base_fit}] + out


