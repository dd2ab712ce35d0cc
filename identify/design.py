"""From identified parameters to the gains a firmware takes (``twr design``).

* :func:`design_twip` — the pendulum's linearised model (5.6)–(5.8) from the robot's
  parameters (Table 5.1 by default), the regular form (5.14)–(5.15), the sliding surface
  (5.18) from chosen reduced-order poles (the roots of (5.23)), the coefficients of the law
  (5.29) in the form (5.41), and an LQR on the same model beside it; both simulated on the
  nonlinear model (5.1) driven through the identified motor from 0.4363 rad.
* :func:`design_wheel_pid` — the differential-drive robot's wheel-speed PID (the Due's
  units: 12-bit PWM counts per rad/s) by pole placement on the first-order speed model the
  motor's parameters give (k_s, k_v, k_a; the feedforward block of params.json only
  cross-checks them); the closed-loop step simulated with the duty's saturation, and
  whether it settles said.

Torques are the two wheels' total [N·m]; the motor parameters refer to the output shaft.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from twr.common.errors import UserError
from twr.models.constants import APPENDIX_C, PWM_FULL, G  # PWM_FULL: the wheel PID's output unit

GRAVITY = G
X0_PITCH = 0.4363  # rad: the thesis's initial tilt (25°)
# the thesis's design (Section 5.5): δ of (5.36) and ρ, and the numbers it prints
THESIS_DELTA = (6.9, 2.2, 13.7)
THESIS_RHO = 5.0
THESIS_A = {"A12": 1.0, "A23": -137.0893, "A34": 1.0, "A43": 219.2744}
THESIS_B = {"B2": 307.7729, "B4": -400.4251}
THESIS_FU2 = {"f2": -153.7336, "f4": 154.0393}
THESIS_REGULAR = {"c": 5.3034 / 6.9, "n3_over_n24": 31.4484, "A43": 219.2744, "B2": -400.4251}
THESIS_LAW = {"scale": 0.0025, "omega2": 6.9, "omega3": 288.4607, "omega4": 8.3966,
              "beta_gain": 400.4251, "gamma_gain": 3.2, "rho": 5.0}
INTEGRAL_POLE_FRACTION = 0.1


@dataclass(frozen=True)
class TwipRobot:
    """Table 5.1; every field with its unit."""

    body_mass_kg: float = 1.008
    wheel_mass_kg: float = 0.179
    wheel_radius_m: float = 0.06
    cog_height_m: float = 0.09            # wheel axis to the body's centre of gravity
    wheel_inertia_kgm2: float = APPENDIX_C.J_M  # Table 5.1's 0.001032 is (C.15)'s J_M
    body_pitch_inertia_kgm2: float = 0.0027
    gravity_mps2: float = GRAVITY

    @property
    def n(self) -> tuple[float, float, float, float]:
        """n1…n4 of (5.2)."""
        M_B, M_W, R, L = self.body_mass_kg, self.wheel_mass_kg, self.wheel_radius_m, self.cog_height_m
        n1 = M_B * L ** 2 + self.body_pitch_inertia_kgm2
        n2 = 2 * M_B * L * R
        n3 = M_B * self.gravity_mps2 * L
        n4 = 4 * (M_B + M_W) * R ** 2 + self.wheel_inertia_kgm2
        return n1, n2, n3, n4


def load_robot(path: Path | None) -> TwipRobot:
    """A robot file (TOML or JSON, fields of :class:`TwipRobot`, optionally under [robot]);
    None: Table 5.1."""
    return load_robot_fields(path)[0]


def load_robot_fields(path: Path | None) -> tuple[TwipRobot, frozenset]:
    """:func:`load_robot` and the names of the fields the file gave."""
    if path is None:
        return TwipRobot(), frozenset()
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
    known = {f.name for f in fields(TwipRobot)}
    unknown = set(doc) - known
    if unknown:
        raise UserError(f"{path}: unknown field(s) {', '.join(sorted(unknown))}; "
                        f"known: {', '.join(sorted(known))}")
    for k, v in doc.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
            raise UserError(f"{path}: {k} = {v!r}: give a positive number in the unit its name says")
    return TwipRobot(**{k: float(v) for k, v in doc.items()}), frozenset(doc)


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
    """The identified motor from ``twr identify``'s params.json."""
    if not path.exists():
        raise UserError(f"{path}: no such file; pass the params.json of `twr identify motor`")
    try:
        p = json.loads(path.read_text())
        drive = p.get("methods", {}).get("drive") or {}
        ff = p.get("feedforward") or {}
        R = drive.get("R_ohm") or p.get("methods", {}).get("electrical", {}).get("R")
        if R is None:
            raise KeyError("R (methods.drive.R_ohm): identify it again with this twr")
        vals = {k: float(p[k]["value"]) for k in ("K_T", "K_E", "B_M", "J_M", "T_i")}
        for k, v in vals.items():
            if p[k].get("shaft", "output") != "output":
                raise UserError(f"{path}: {k} refers to the {p[k]['shaft']} shaft; the design needs "
                                "the output shaft's")
    except (ValueError, KeyError, TypeError) as e:
        raise UserError(f"{path}: not a params.json of `twr identify motor` ({e})") from None
    m = DriveMotor(**vals, R=float(R), supply_v=float(drive.get("supply_v", 12.0)),
                   k_s=ff.get("k_s", {}).get("value"), k_v=ff.get("k_v", {}).get("value"),
                   k_a=ff.get("k_a", {}).get("value"))
    bad = [k for k, v in asdict(m).items() if v is not None and not (math.isfinite(v) and v > 0)
           and k not in ("B_M", "T_i")]
    if bad:
        raise UserError(f"{path}: {', '.join(bad)} must be positive and finite to design with")
    return m


# ---------------------------------------------------------------- the pendulum

def twip_model(robot: TwipRobot) -> dict:
    """(5.7)–(5.8) and the regular form (5.13)–(5.15) from n1…n4."""
    n1, n2, n3, n4 = robot.n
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


FEEDFORWARD_TOLERANCE = 0.10  # the feedforward fit and the motor's parameters agree this well


def motor_feedforward(m: DriveMotor) -> tuple[float, float, float]:
    """k_s [V], k_v [V·s/rad], k_a [V·s²/rad] of V = k_s·sgn ω + k_v·ω + k_a·ω' from the
    motor's parameters (output shaft): (C.1)-(C.3) at steady current."""
    return m.T_i * m.R / m.K_T, m.K_E + m.R * m.B_M / m.K_T, m.R * m.J_M / m.K_T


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


def law_coefficients(model: dict, delta, rho: float) -> dict:
    """(5.29) in the form (5.41): u = scale·{ω2·δ1 + ω3·(…) + ω4·(…) + [beta_gain·β +
    gamma_gain·γ + ρ]·σ/|σ|}."""
    n1, n2, n3, n4 = model["n"]
    d1, d2, d3 = delta
    det, c, B2 = model["det"], model["c"], model["B2"]
    return {"scale": -1.0 / B2, "omega2": d1, "omega3": n3 * n4 / det + n3 / (n2 + n4) * d2,
            "omega4": d3 - c * d1, "beta_gain": abs(B2), "gamma_gain": abs(d2) + 1.0, "rho": rho}


def motor_limit_torque(m: DriveMotor) -> float:
    """The two motors' stall torque at the supply [N·m]: what u saturates at."""
    return 2 * m.K_T * m.supply_v / m.R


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


def smc_controller(model: dict, delta, rho: float, eps: float = 0.05):
    """(5.29) for x_d = 0 with the bounds (5.35), a boundary layer ``eps`` (as the firmware)."""
    n1, n2, n3, n4 = model["n"]
    law = law_coefficients(model, delta, rho)
    c = model["c"]
    d1, d2, d3 = delta

    def u(x):
        w2 = x[1] + c * x[3]
        sigma = d1 * x[0] + d2 * w2 + d3 * x[2] + x[3]
        beta = abs(x[3]) / 40 + 7 / 200 * math.sin(x[3]) ** 2
        gamma = 217.6284 * (11 / 200 * abs(x[1]) + 6 / 125 * math.sin(x[1]) ** 2) + 5.0
        gain = law["beta_gain"] * beta + law["gamma_gain"] * gamma + rho
        inner = (law["omega2"] * w2 + law["omega3"] * x[2] + law["omega4"] * x[3]
                 + gain * sigma / (abs(sigma) + eps))
        return law["scale"] * inner
    return u


def simulate_twip(robot: TwipRobot, m: DriveMotor, controller, seconds: float = 5.0,
                  x0=(0.0, 0.0, X0_PITCH, 0.0), period: float = 0.01, h: float = 1e-3) -> dict:
    """The nonlinear model (5.1) with the controller's torque realised by the motors: the
    duty that gives it at steady current, saturated at the supply, and the torque that duty
    really gives (back-EMF and viscous friction on the relative shaft speed)."""
    n1, n2, n3, n4 = robot.n
    x = np.array(x0, float)
    t, ts, pitch, torque = 0.0, [], [], []
    u_cmd = 0.0
    steps = int(round(seconds / h))
    every = int(round(period / h))
    sat = 0
    peak = 0.0
    for k in range(steps + 1):
        if k % every == 0:
            u_cmd = float(controller(x))
            peak = max(peak, abs(u_cmd))
        rel = x[1] - x[3]
        v = m.R * (0.5 * u_cmd) / m.K_T + m.K_E * rel
        if abs(v) > m.supply_v:
            sat += 1
        v = max(-m.supply_v, min(m.supply_v, v))
        u = 2 * (m.K_T * (v - m.K_E * rel) / m.R - m.B_M * rel)
        ts.append(t)
        pitch.append(float(x[2]))
        torque.append(u)
        if abs(x[2]) > 1.35:  # on the floor
            break
        s, c = math.sin(x[2]), math.cos(x[2])
        M = np.array([[n1, n2 * c], [n2 * c, n4]])
        rhs = np.array([n3 * s - u, u + n2 * s * x[3] ** 2])
        th_dd, psi_dd = np.linalg.solve(M, rhs)
        x = x + h * np.array([x[1], psi_dd, x[3], th_dd])
        t += h
    pitch_a = np.array(pitch)
    after = pitch_a[np.array(ts) >= min(3.0, seconds) - 1e-9]
    return {"t": ts, "pitch": pitch, "torque": torque, "fell": bool(abs(pitch_a).max() > 1.35),
            "pitch_at_end": float(pitch_a[-1]),
            "max_pitch_after_3s": float(np.abs(after).max()) if len(after) else None,
            "saturated_fraction": sat / (steps + 1), "peak_demand_nm": peak,
            "stall_torque_nm": motor_limit_torque(m)}


# Well damped: the thesis's own δ place a lightly damped pair at −2.09 ± 6.87j (ζ ≈ 0.29)
DEFAULT_POLES = (-3.0, -4.0, -5.0)


def design_twip(robot: TwipRobot, motor: DriveMotor, poles="default", rho: float = THESIS_RHO) -> dict:
    """``poles``: three reduced-order poles, "default" (:data:`DEFAULT_POLES`) or "thesis"
    (those of the thesis's δ, :func:`thesis_poles`)."""
    model = twip_model(robot)
    if isinstance(poles, str):
        if poles not in ("default", "thesis"):
            raise UserError(f"--poles {poles}: give three poles, 'default' or 'thesis'")
        poles = thesis_poles() if poles == "thesis" else np.array(DEFAULT_POLES, complex)
    poles = np.asarray(poles, complex)
    delta = surface_from_poles(model, poles)
    law = law_coefficients(model, delta, rho)
    lq = lqr(model, motor)
    sim_smc = simulate_twip(robot, motor, smc_controller(model, delta, rho))
    K = np.array(lq["K"])
    sim_lqr = simulate_twip(robot, motor, lambda x: -float(K @ x))
    A, B, fu = model["A"], model["B"], model["f_u2"]
    mine = {"A23": A[1, 2], "A43": A[3, 2], "B2": B[1], "B4": B[3], "f2": fu[1], "f4": fu[3]}
    thesis = {"A23": THESIS_A["A23"], "A43": THESIS_A["A43"], **THESIS_B, **THESIS_FU2}
    return {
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
        "gains": {"controller": "twip_smc", "delta1": delta[0], "delta2": delta[1], "delta3": delta[2],
                  "rho": rho, "k1": 0.0, "k2": 0.0, "delta": 0.0, "kp": 0.0, "ki": 0.0, "kd": 0.0},
        "_traces": {"smc": sim_smc, "lqr": sim_lqr},
    }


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
    for f in fields(TwipRobot):
        if f.name == "gravity_mps2":
            continue
        v0 = getattr(base, f.name)

        def res(x, name=f.name, v0=v0):
            return numbers(TwipRobot(**{**asdict(base), name: v0 * math.exp(x[0])})) / target - 1

        sol = least_squares(res, [0.0])
        out.append({"field": f.name, "table_5_1": v0, "value": v0 * math.exp(sol.x[0]),
                    "rms_misfit_pct": 100 * float(np.sqrt(np.mean(sol.fun ** 2)))})
    base_fit = 100 * float(np.sqrt(np.mean((numbers(base) / target - 1) ** 2)))
    out.sort(key=lambda r: r["rms_misfit_pct"])
    return [{"field": "(Table 5.1 as printed)", "table_5_1": None, "value": None,
             "rms_misfit_pct": base_fit}] + out


# ---------------------------------------------------------------- the wheel PID

def design_wheel_pid(m: DriveMotor, bandwidth_hz: float = 4.0, period_s: float = 0.01,
                     wheel_load_kgm2: float = 0.0) -> dict:
    """PI(D) on the wheel speed by pole placement on the first-order model
    ω' = (V − k_s·sgn ω − k_v·ω)/k_a (k_a grown by the wheel's share of the robot's mass):
    the error's poles at −2π·bandwidth and a tenth of it (the integral, slow: the
    feedforward carries the steady state), the derivative term zero (a first-order plant
    needs none), in the Due's units (12-bit PWM counts per rad/s of error)."""
    if not (bandwidth_hz > 0 and math.isfinite(bandwidth_hz)):
        raise UserError(f"--bandwidth {bandwidth_hz}: give a positive frequency in Hz")
    if not (period_s > 0 and math.isfinite(period_s)):
        raise UserError(f"--period {period_s}: give a positive control period in seconds")
    # the plant from the motor's parameters, one source of truth; the feedforward block's
    # k_s, k_v, k_a (fitted to the same data) only cross-check them
    k_s, k_v, k_a_motor = motor_feedforward(m)
    k_a = k_a_motor + m.R * wheel_load_kgm2 / m.K_T
    wn = 2 * math.pi * bandwidth_hz
    nyquist_hz = 0.5 / period_s
    if bandwidth_hz <= k_v / k_a / (2 * math.pi):
        raise UserError(f"--bandwidth {bandwidth_hz:g} Hz is slower than the motor itself "
                        f"({k_v / k_a / (2 * math.pi):.2f} Hz open loop): raise it")
    if bandwidth_hz > nyquist_hz / 5:
        raise UserError(f"--bandwidth {bandwidth_hz:g} Hz is too close to the control rate "
                        f"({1 / period_s:g} Hz): keep it under {nyquist_hz / 5:g} Hz")
    # V = Kp·e + Ki·∫e on top of the feedforward, which carries the steady state: the error
    # obeys k_a·e'' + (k_v + Kp)·e' + Ki·e = 0.  Kp puts its fast pole at the bandwidth,
    # Ki a slow one at a tenth of it, for the drift the feedforward misses (an integral as
    # fast as the loop would overshoot a step by a third)
    slow = INTEGRAL_POLE_FRACTION * wn
    kp_v = k_a * (wn + slow) - k_v
    ki_v = k_a * wn * slow
    per_volt = PWM_FULL / m.supply_v  # PWM counts per volt
    gains = {"controller": "pid", "kp": kp_v * per_volt, "ki": ki_v * per_volt, "kd": 0.0,
             "k1": 0.0, "k2": 0.0, "rho": 0.0, "delta": 0.0, "delta1": 0.0, "delta2": 0.0, "delta3": 0.0}
    step = simulate_wheel_step(m, k_s, k_v, k_a, kp_v, ki_v, period_s)
    warnings = feedforward_disagreements(m)
    if step["settling_s_2pct"] is None:
        warnings.append(f"the simulated step did not settle within {step['seconds']:g} s "
                        f"(duty saturated in {step['saturated_updates']} of {step['updates']} updates): "
                        "lower --bandwidth, or check the motor's J_M and B_M")
    elif step["saturated_updates"] > step["updates"] / 2:
        warnings.append(f"the duty saturated in {step['saturated_updates']} of {step['updates']} updates: "
                        "the motor cannot follow this bandwidth; lower --bandwidth")
    return {"model": {"k_s": k_s, "k_v": k_v, "k_a": k_a, "open_loop_pole_hz": k_v / k_a / (2 * math.pi),
                      "shaft": "output", "from": "K_T, K_E, R, B_M, J_M, T_i of the motor (C.1-C.7)"},
            "warnings": warnings,
            "bandwidth_hz": bandwidth_hz, "period_s": period_s,
            "gains_volts": {"kp": kp_v, "ki": ki_v, "kd": 0.0, "units": "V per rad/s, V per rad"},
            "gains": gains, "units": "kp: 12-bit PWM counts (of 4095) per rad/s; ki: per rad; kd: per rad/s²",
            "feedforward": {"k_s_duty": k_s / m.supply_v, "k_v_duty": k_v / m.supply_v},
            "step": {k: v for k, v in step.items() if k not in ("t", "omega", "duty")},
            "_traces": step}


def simulate_wheel_step(m: DriveMotor, k_s, k_v, k_a, kp_v, ki_v, period_s, target=None,
                        seconds: float | None = None) -> dict:
    """A step of the reference to 60 % of the no-load speed: the discrete PI at ``period_s``
    plus the feedforward, the duty saturated, on the first-order model, for ``seconds``
    (default: 1.5 s, or four time constants of the slow integral pole if longer)."""
    if seconds is None:
        slow = ki_v / (kp_v + k_v) if kp_v + k_v > 0 and ki_v > 0 else 1.0  # ≈ the slow pole [1/s]
        seconds = max(1.5, math.ceil(40.0 / slow) / 10)
    target = target if target is not None else 0.6 * (m.supply_v - k_s) / k_v
    h = 1e-4
    w, integ, t, v = 0.0, 0.0, 0.0, 0.0
    ts, ws, duty = [], [], []
    every = max(1, int(round(period_s / h)))
    sat = updates = 0
    for k in range(int(seconds / h) + 1):
        if k % every == 0:
            updates += 1
            e = target - w
            integ = max(-50.0, min(50.0, integ + e * period_s))
            v = k_s * (1 if target > 0 else -1) + k_v * target + kp_v * e + ki_v * integ
            if abs(v) > m.supply_v:
                sat += 1
            v = max(-m.supply_v, min(m.supply_v, v))
        drive = v - (k_s * math.copysign(1.0, w) if w != 0 else math.copysign(min(abs(v), k_s), v))
        w += h * (drive - k_v * w) / k_a
        t += h
        ts.append(t)
        ws.append(w)
        duty.append(v / m.supply_v)
    ws_a = np.array(ws)
    overshoot = max(0.0, (ws_a.max() - target) / target)
    outside = np.nonzero(np.abs(ws_a - target) > 0.02 * abs(target))[0]
    if not len(outside):
        settle: float | None = 0.0
    elif outside[-1] >= len(ws_a) - max(1, int(round(0.1 / h))):  # still outside at the end
        settle = None
    else:
        settle = float(ts[outside[-1]])
    return {"t": ts, "omega": ws, "duty": duty, "target_rad_s": target, "overshoot": overshoot,
            "settling_s_2pct": settle, "saturated_updates": sat, "updates": updates,
            "seconds": seconds}
