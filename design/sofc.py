"""The pendulum's static output feedback SMC on a slope (``twr design sofc``, Chapter 6).

From the robot (Table 6.1 by default, with its body's and wheels' friction c_b, c_r) and the
slope: the desired pitch x2_d of (6.9), the linear model (6.7) beside the printed (6.53),
the transform T of (6.12) (printed (6.56)), the regular form (6.15)–(6.16) (printed (6.57)),
the Lyapunov solution P_z1 of (6.40) (printed (6.58)), Theorem 6.1's condition (6.41), and
the law (6.49) in the form (6.59): its scale −1/(ΓCB), its equivalent-control terms and its
constant switching gain.  The admissible region of K1, K2 (Fig. 6.2) is Assumption 6.2's:
K positive with Â11 = Ã11 + Ã12 K C̃2 Hurwitz.

The firmware's law holds (6.53) as its model (built in); ``set_gains``' ``twip_sofc`` gives it
K1, K2, the switching gain and the boundary layer.  The design simulates exactly that law on
the simulator's plant (6.1) on the slope, driven through the identified motor.

States in the thesis's order x = [Ω_W, θ_p, Ω̇_W, θ̇_p], outputs y = [Ω_W, θ_p, θ̇_p]; torques
are the two wheels' total [N·m]; the motor parameters refer to the output shaft.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import numpy as np

from twr.common.errors import UserError
from twr.models.constants import FALLEN_RAD
from twr.models.laws import TwipSofc, on_true_state, sofc_transform
from twr.models.pendulum import SECTION_6_3_X0, Twip, TwipParams, desired_pitch, slope_torque

from .motor import DriveMotor, motor_limit_torque, plant_motor
from .result import Design, gains_fields

THESIS = TwipSofc()  # the constants Section 6.3 states, on the printed model (6.53)
THESIS_SLOPE_DEG = 5.0
THESIS_X2D = 0.1368                                    # (6.9) at 5°
THESIS_T_ROW1 = (0.0, 0.0, -1.0, -0.75252)            # (6.56)'s first row
THESIS_REGULAR = np.array([[-16.507, 122.98, 63.863, -12.422], [-1, 7.45, 5.7192, -0.75252],
                           [0, -9.9, -7.6, 1], [-72.495, 1129.8, 1057.6, -114.04]])  # (6.57)
THESIS_E = (33.014, 0.0, 0.0, 125.19)                  # (6.57)'s TE
THESIS_P = np.array([[0.0378, -0.1237, -0.0689], [-0.1237, 6.4488, 3.3671], [-0.0689, 3.3671, 2.0205]])
THESIS_LAW = {"scale": 0.00298, "eq_y2": 206.83, "eq_y3": -124.43, "switching_gain": 2972.7,
              "zeta_sin_y2": 83.855, "zeta_norm_y": 134.17, "xi_sin2_y3": 0.62595, "xi_y1": 0.1252}  # (6.59)
THESIS_POINT = {"ez1": 33.744, "Pez1": 117.75, "y1": 16.324}  # where Section 6.3 checks (6.41)
SOFC_X0 = SECTION_6_3_X0
HOLD_RAD = 0.05       # |pitch − x2_d| from 3 s on: holds the slope pitch
# what the firmware's limits leave of a slope's equilibrium: x2_d this far inside the fall
# limit (the law's transient swings about it), and the torque that holds the robot still
# there (c5 of (6.2)) at most this share of the two motors' stall torque (the rest is the
# law's to catch the robot with)
FALL_MARGIN_RAD = 0.1
HOLD_TORQUE_SHARE = 0.8
BOUNDARY_LAYERS = (10.0, 15.0, 20.0, 30.0, 40.0)  # tried when the law chatters in saturation
BOUNDS = {"zeta1": 0.25, "zeta2": 0.4, "xi1": 0.005, "xi2": 0.001}  # (6.54)–(6.55)


def unholdable(p: TwipParams, motor: DriveMotor) -> str | None:
    """Why the firmware cannot hold the robot still on its slope, or None: x2_d beyond the
    fall limit less its margin, or the holding torque beyond the motors' share."""
    x2d, stall = desired_pitch(p), motor_limit_torque(motor)
    if abs(x2d) > FALLEN_RAD - FALL_MARGIN_RAD:
        return (f"its equilibrium pitch x2_d = {x2d:.4f} rad (6.9) lies within {FALL_MARGIN_RAD:g} rad of the "
                f"firmware's fall limit {FALLEN_RAD:g} rad, where it stops the motors")
    hold = abs(slope_torque(p))
    if hold > HOLD_TORQUE_SHARE * stall:
        return (f"holding the robot there takes {hold:.3g} N·m (c5 of (6.2)), more than "
                f"{HOLD_TORQUE_SHARE:.0%} of the motors' {stall:.3g} N·m stall torque")
    return None


def largest_slope_deg(robot: TwipParams, motor: DriveMotor) -> float:
    """The steepest slope [°, to 0.1°] the firmware's limits leave holdable (:func:`unholdable`)."""
    lo, hi = 0.0, 30.0
    if unholdable(replace(robot, slope_rad=math.radians(hi)), motor) is None:
        return hi
    while hi - lo > 0.05:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if unholdable(replace(robot, slope_rad=math.radians(mid)), motor) is None else (lo, mid)
    return math.floor(lo * 10) / 10


def sofc_robot(robot: TwipParams, slope_deg: float) -> TwipParams:
    if not (math.isfinite(slope_deg) and -30.0 <= slope_deg <= 30.0):
        raise UserError(f"--slope {slope_deg}: an inclination in degrees; give a value in -30..30")
    return replace(robot, slope_rad=math.radians(slope_deg))


def linear_model(p: TwipParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, E, x2_d) of (6.7) about x_d = [0, x2_d, 0, 0] with x2_d of (6.9)."""
    x2d = desired_pitch(p)
    c1, c2, c3, c4 = p.n
    a = p.alpha
    c5 = slope_torque(p)
    det = c1 * c4 - c2 ** 2 * math.cos(x2d + a) ** 2
    lin = math.cos(a) - x2d * math.sin(a)  # cos(x2_d + α) to first order, as (6.7) writes it
    cb, cr = p.c_b, p.c_r
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [0, (-c2 * c3 * math.cos(a) + 2 * c2 * c3 * x2d * math.sin(a)) / det, -c1 * cr / det,
                   cb * (c1 + c2 * lin) / det],
                  [0, (c3 * c4 - c2 * c5 * math.sin(a)) / det, cr * c2 * lin / det,
                   -cb * (c4 + c2 * lin) / det]])
    B = np.array([0, 0, (c1 + c2 * lin) / det, -(c4 + c2 * lin) / det])
    E = np.array([0, 0, -c1 / det, c2 * lin / det])
    return A, B, E, x2d


def a11(A, B, K1: float, K2: float) -> np.ndarray:
    """Â11 of (6.15): the reduced-order sliding dynamics' matrix."""
    t = sofc_transform(B, K1, K2)
    return (t @ A @ np.linalg.inv(t))[:3, :3]


def broken_condition(A, B, K1: float, K2: float) -> str | None:
    """Which of Assumption 6.2's conditions K1, K2 break (None: in the admissible region)."""
    if not (K1 > 0 and K2 > 0 and math.isfinite(K1) and math.isfinite(K2)):
        return (f"K1 = {K1:g}, K2 = {K2:g} breaks Assumption 6.2: K = [K1, K2] must be positive")
    worst = max(np.linalg.eigvals(a11(A, B, K1, K2)), key=lambda v: v.real)
    if worst.real >= 0:
        return (f"K1 = {K1:g}, K2 = {K2:g} is outside the admissible region (Fig. 6.2): Assumption 6.2 needs "
                f"Â11 = Ã11 + Ã12·K·C̃2 Hurwitz, and it has an eigenvalue {worst.real:.3g}"
                f"{worst.imag:+.3g}j with a real part ≥ 0 (a larger K2 or a smaller K1 brings it back)")
    return None


def region(A, B, k1s: np.ndarray, k2s: np.ndarray) -> np.ndarray:
    """The largest real part of Â11's eigenvalues over the grid (rows K2, columns K1)."""
    return np.array([[max(np.linalg.eigvals(a11(A, B, k1, k2)).real) for k1 in k1s] for k2 in k2s])


def law_numbers(A, B, E, K1: float, K2: float, x2d: float, delta: float, rho: float) -> dict:
    """T, the regular form, P_z1, (6.41)'s terms and the law (6.59) on the model (A, B, E)."""
    import scipy.linalg

    law = TwipSofc(A=A, B=B, E=E, x2d=x2d, K1=K1, K2=K2, delta=delta, rho=rho)
    g = law.c_gains
    t = law.T
    ra, rb, re = law.regular_form()
    P = scipy.linalg.solve_continuous_lyapunov(ra[:3, :3].T, -np.eye(3))  # (6.40), Q_z1 = I
    recon = np.array([[g.reconstruct[i][j] for j in range(3)] for i in range(4)])
    gca = np.array([g.gca[i] for i in range(4)])
    z_d = t @ np.array([0.0, x2d, 0.0, 0.0])
    offset = ra[:3, :3] @ z_d[:3] + ra[:3, 3] * z_d[3]  # Â11 z1d + Â12 z2d − ż1d, ż1d = 0
    gcb, gce = float(g.gcb), float(g.gce)
    return {"T": t, "regular_A": ra, "TB": rb, "TE": re, "P": P,
            "a11_eigenvalues": np.linalg.eigvals(ra[:3, :3]),
            "E1_norm": float(np.linalg.norm(re[:3])), "zd_offset": float(np.linalg.norm(offset)),
            "scale": -1.0 / gcb, "eq": gca @ recon, "switching_gain": float(g.constant_gain),
            "gcb": gcb, "gce": gce, "gca_norm": float(np.linalg.norm(gca)),
            "bound_terms": {"zeta_sin_y2": abs(gcb) * BOUNDS["zeta1"], "zeta_norm_y": abs(gcb) * BOUNDS["zeta2"],
                            "xi_sin2_y3": abs(gce) * BOUNDS["xi1"], "xi_y1": abs(gce) * BOUNDS["xi2"]}}


def condition_6_41(num: dict, ez1: float, pez1: float, y1: float, with_offset: bool = True) -> tuple[float, float]:
    """(left, right) of (6.41) at ‖e_z1‖ = ``ez1``, ‖P e_z1‖ = ``pez1``, ‖y1‖ = ``y1``, with the
    bounds ξ1 ≤ 0.005, ξ2 ≤ 0.001‖y1‖ and Q_z1 = I; ``with_offset``: with the term
    ‖Â11 z1d + Â12 z2d‖ that the slope's x_d adds."""
    xi = BOUNDS["xi1"] + BOUNDS["xi2"] * y1
    right = pez1 * (num["E1_norm"] * xi + (num["zd_offset"] if with_offset else 0.0))
    return 0.5 * ez1 ** 2, right


def ultimate_bound(num: dict, y1: float) -> float:
    """The radius beyond which (6.41) holds in every direction: ‖e_z1‖ > 2 λmax(P) (‖Ẽ1‖ ξ + ‖offset‖)."""
    lam = float(max(np.linalg.eigvalsh(num["P"])))
    return 2 * lam * (num["E1_norm"] * (BOUNDS["xi1"] + BOUNDS["xi2"] * y1) + num["zd_offset"])


def simulate_sofc(robot: TwipParams, m: DriveMotor, law: TwipSofc, seconds: float = 10.0,
                  x0=SOFC_X0, h: float = 1e-3) -> dict:
    """The plant (6.1) on the robot's slope with the identified motor under the firmware's
    law (10 ms task, the motors' Coulomb torque fed forward, the duty saturated at ±1), from
    y0 of Section 6.3, with the firmware's limits: past the fall limit it stops the motors
    and the run ends as fallen.  (The watchdog does not trip: `design upload` pings.)"""
    plant = Twip(robot, plant_motor(m), x0=x0)
    steps = int(round(seconds / h)) + 1
    ts, pitch, wheel, torque = [], [], [], []
    sat = 0
    for k, u, duty in on_true_state(plant, lambda x: law(np.array([x[0], x[2], x[3]]))[0], steps,
                                    compensate_friction=True):
        sat += abs(duty) >= 1.0
        ts.append(k * h)
        pitch.append(float(plant.x[2]))
        wheel.append(float(plant.x[0]))
        torque.append(u)
        if abs(plant.x[2]) >= FALLEN_RAD:  # the firmware says fallen and stops the motors
            break
    err = np.abs(np.array(pitch) - law.x2d)
    after = err[np.array(ts) >= 3.0 - 1e-9]
    return {"t": ts, "pitch": pitch, "wheel": wheel, "torque": torque,
            "fell": bool(np.abs(pitch).max() >= FALLEN_RAD), "fall_limit_rad": FALLEN_RAD,
            "max_pitch_error_after_3s": float(after.max()) if len(after) else None,
            "max_wheel_rad": float(np.abs(wheel).max()), "saturated_fraction": sat / steps,
            "stall_torque_nm": motor_limit_torque(m)}


def design_sofc(robot: TwipParams, motor: DriveMotor, slope_deg: float = THESIS_SLOPE_DEG,
                K1: float = THESIS.K1, K2: float = THESIS.K2, delta: float = THESIS.delta,
                rho: float = THESIS.rho, eps: float = THESIS.eps, warnings=()) -> Design:
    robot = sofc_robot(robot, slope_deg)
    A, B, E, x2d = linear_model(robot)
    for name, v in (("--delta", delta), ("--rho", rho), ("--boundary-layer", eps)):
        if not (v > 0 and math.isfinite(v)):
            raise UserError(f"{name} {v:g}: give a positive number")
    broken = broken_condition(THESIS.A, THESIS.B, K1, K2) or broken_condition(A, B, K1, K2)
    if broken:
        raise UserError(broken + "; no gains written")
    why = unholdable(robot, motor)
    if why:
        raise UserError(f"--slope {slope_deg:g}: {why}; the largest slope this robot holds is "
                        f"{math.copysign(largest_slope_deg(robot, motor), slope_deg):g}°; no gains written")
    mine = law_numbers(A, B, E, K1, K2, x2d, delta, rho)
    printed = law_numbers(THESIS.A, THESIS.B, THESIS.E, K1, K2, x2d, delta, rho)
    # what the firmware runs after the upload: (6.53), the design's K and switching gain
    fw = TwipSofc(x2d=x2d, K1=K1, K2=K2, delta=0.0, rho=mine["switching_gain"], eps=eps)
    sim = simulate_sofc(robot, motor, fw)
    holds = _holds(sim)
    thesis_left, thesis_right = condition_6_41(printed, THESIS_POINT["ez1"], THESIS_POINT["Pez1"], THESIS_POINT["y1"])
    doc = {
        "robot": asdict(robot), "slope_deg": slope_deg, "x2d_rad": x2d,
        "model_6_7": {"A": A, "B": B, "E": E}, "model_6_53": {"A": THESIS.A, "B": THESIS.B, "E": THESIS.E},
        "K": [K1, K2], "delta": delta, "rho": rho, "boundary_layer": eps,
        "on_6_7": _public(mine), "on_6_53": _public(printed),
        "theorem_6_1": {
            "thesis_point": THESIS_POINT, "left": thesis_left, "right": thesis_right,
            "right_without_offset": condition_6_41(printed, THESIS_POINT["ez1"], THESIS_POINT["Pez1"],
                                                   THESIS_POINT["y1"], with_offset=False)[1],
            "ultimate_bound_ez1": ultimate_bound(mine, sim["max_wheel_rad"]),
            "y1_from_simulation": sim["max_wheel_rad"]},
        "simulation": {k: v for k, v in sim.items() if k not in ("t", "pitch", "wheel", "torque")},
        "gains": gains_fields("twip_sofc", sofc_k1=K1, sofc_k2=K2, sofc_switching_gain=mine["switching_gain"],
                              sofc_boundary_layer=eps),
        "verdict": "holds the slope pitch" if holds else "does not",
        "warnings": list(warnings),
        "failure": None if holds else _failure(sim, _chatter(robot, motor, fw, mine, sim)),
    }
    return Design("sofc", doc, {"sofc": sim})


def _holds(sim: dict) -> bool:
    peak = sim["max_pitch_error_after_3s"]
    return not sim["fell"] and peak is not None and peak <= HOLD_RAD


def _chatter(robot: TwipParams, motor: DriveMotor, fw: TwipSofc, mine: dict, sim: dict) -> str | None:
    """When the law's switching term alone asks more than the motors give, it chatters in
    saturation (a limit cycle about x2_d, on flat ground too): what it asks, and the
    smallest wider boundary layer that holds in the same simulation, if one does."""
    ask, stall = abs(mine["scale"]) * mine["switching_gain"], sim["stall_torque_nm"]
    if sim["saturated_fraction"] <= 0.05 or ask <= stall:
        return None
    fix = next((eps for eps in BOUNDARY_LAYERS if eps > fw.eps
                and _holds(simulate_sofc(robot, motor, replace(fw, eps=eps)))), None)
    return (f"the switching term asks up to {ask:.3g} N·m of the motors' {stall:.3g} N·m stall torque, so the law "
            f"chatters in saturation ({100 * sim['saturated_fraction']:.0f} % of the time) into a limit cycle "
            "about x2_d; " + (f"--boundary-layer {fix:g} holds in the same simulation" if fix is not None else
                              "no boundary layer up to 40 holds it: lower --rho or --delta"))


def _public(num: dict) -> dict:
    out = {k: v for k, v in num.items() if k != "a11_eigenvalues"}
    out["a11_eigenvalues"] = [f"{v.real:.4g}{v.imag:+.4g}j" for v in num["a11_eigenvalues"]]
    return out


def _failure(sim: dict, chatter: str | None = None) -> str:
    peak = sim["max_pitch_error_after_3s"]
    what = (f"fell (past the firmware's fall limit {FALLEN_RAD:g} rad) before 3 s" if peak is None else
            f"{'fell' if sim['fell'] else 'did not hold the slope pitch'} (max |pitch − x2_d| from 3 s "
            f"{peak:.3f} rad, bound {HOLD_RAD:g})")
    cause = chatter or (f"the motors saturated {100 * sim['saturated_fraction']:.0f} % of the time (stall torque "
                        f"{sim['stall_torque_nm']:.3g} N·m): a gentler slope or stronger motors"
                        if sim["saturated_fraction"] > 0.05 else "choose K1, K2 deeper in the admissible region")
    return f"the simulated pendulum {what}: {cause}"
