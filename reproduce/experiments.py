"""The experiments: Chapter 4's three tracking cases, Section 5.5's balance and Section
6.3's slope, each run, measured, drawn and compared with the thesis."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import figures
from .metrics import (
    BALANCE_RAD,
    ERROR_AT_S,
    SETTLE_M,
    SLOPE_BAND_RAD,
    X2D_RAD,
    balance_metrics,
    pitch_metrics,
    slope_metrics,
    settling_time,
    tracking_metrics,
    twmr_metrics,
)
from .idealised import balance_ideal, slope_ideal, twmr_ideal
from .run import run_logged, thesis_simulation

LAW_STYLE = {"smc": "C0-", "pid": "C3-"}  # line styles of the twmr's two laws
SLOPE_DEG, SLOPE_DISTURBANCE = 5.0, 0.5  # Section 6.3's slope; disturbances at half their bounds
# experiment -> (full, quick) device seconds
DURATIONS = {"line": (20.0, 12.0), "circle": (20.0, 12.0), "lemniscate": (63.0, 25.0),  # 20π s: a cycle
             "balance": (10.0, 6.0), "slope": (10.0, 6.0)}
TWMR_CASES = {  # trajectory -> (case, figures, thesis's settling statements SMC, PID [s])
    "line": ("Case 1: line (4.50)", "4.6-4.11", 4.0, 8.0),
    "circle": ("Case 2: circle (4.51)", "4.12-4.17", 2.0, 7.0),
    "lemniscate": ("Case 3: lemniscate (4.52), (4.57)-(4.58)", "4.18-4.23", 3.0, 20.0),
}


@dataclass
class Experiment:
    key: str
    title: str
    figures: str
    setup: str
    table: list[tuple]  # (what, measured, thesis, verdict)
    disagreements: list[str]
    pngs: dict[str, bytes]
    csvs: dict[str, bytes]
    numbers: dict


def _fmt(v) -> str:
    return "never" if v is None else f"{v:.3g}"


def _secs(v) -> str:
    return "never" if v is None else f"{v:.3g} s"


def twmr_experiment(traj: str, seconds: float, seed: int, work: Path, say) -> Experiment:
    from twr.models.drive import TRAJECTORIES

    case, figs, _, _ = TWMR_CASES[traj]
    runs = {}
    for law in ("smc", "pid"):
        say(f"twmr {traj}, {law.upper()}: {seconds:g} s")
        runs[law] = run_logged("twmr", seconds, work / f"twmr-{traj}-{law}.mcap", seed,
                               trajectory=traj, controller=law)
    m = {law: twmr_metrics(s) for law, s in runs.items()}
    ideal = twmr_ideal(traj, seconds)  # the thesis's own simulation: the kinematic model
    mi = {law: tracking_metrics(sim["t"], sim["error_m"], sim["v"], sim["v_d"]) for law, sim in ideal.items()}
    qd0, q0 = TRAJECTORIES[traj]
    table, dis = _twmr_verdicts(traj, m, mi)
    pose = {law: runs[law]["twmr_pose"] for law in runs}
    ref = pose["smc"]
    true = {law: runs[law]["truth"] for law in runs}
    err = {law: np.hypot(q["x"] - q["x_d"], q["y"] - q["y_d"]) for law, q in true.items()}
    pngs = {
        f"twmr-{traj}-path.png": figures.figure([("y [m]", "x [m]", [
            ("reference", ref["x_d"], ref["y_d"], "k--"),
            *[(law.upper(), p["x"], p["y"], LAW_STYLE[law]) for law, p in pose.items()],
            *[(f"{law.upper()}, the equations", sim["q"][:, 0], sim["q"][:, 1], LAW_STYLE[law][:2] + ":")
              for law, sim in ideal.items()]])],
            f"{case}: motion in the plane (thesis Fig {figs.split('-')[0]})", equal=True),
        f"twmr-{traj}-errors.png": figures.figure([
            ("|position error| [m], true", "t [s]", [(law.upper(), q["t"], err[law], LAW_STYLE[law])
                                                    for law, q in true.items()]),
            ("θ_d − θ [rad]", "t [s]", [
                (law.upper(), p["t"], np.angle(np.exp(1j * (p["theta_d"] - p["theta"]))), LAW_STYLE[law])
                for law, p in pose.items()])],
            f"{case}: tracking errors"),
        f"twmr-{traj}-control.png": figures.figure([
            ("v [m/s]", "t [s]", [("v_d", ref["t"], ref["v_d"], "k--")] + [
                (law.upper(), p["t"], p["v"], LAW_STYLE[law]) for law, p in pose.items()]),
            ("ω [rad/s]", "t [s]", [("ω_d", ref["t"], ref["omega_d"], "k--")] + [
                (law.upper(), p["t"], p["omega"], LAW_STYLE[law]) for law, p in pose.items()])],
            f"{case}: control signals (linear and angular velocity)"),
    }
    csvs = {f"twmr-{traj}-{law}.csv": figures.csv({k: p[k] for k in ("t", "x", "y", "theta", "x_d", "y_d", "theta_d",
                                                                "v", "omega", "v_d", "omega_d")})
            for law, p in pose.items()}
    setup = (f"q_d(0) = {list(qd0)}, q(0) = {list(q0)} (Section 4.5.1); Table 4.1 gains; "
             f"{seconds:g} s; the PID baseline is `--controller pid` (Kanayama-structured PI on each "
             "posture error, critically damped at 1 rad/s for v_d = 0.2 m/s); the position error is the "
             "true posture's (the simulated board's `truth`) from the firmware's reference; the paths and "
             "headings as the firmware streams them (`twmr_pose`, encoder odometry and gyrodometry heading)")
    setup += ("; beside it, the thesis's own simulation: the same laws on the kinematic model (4.4), "
              "commanded velocities applied exactly, the true posture fed back every 10 ms")
    return Experiment(f"twmr-{traj}", f"Chapter 4, {case}", figs, setup, table, dis, pngs, csvs,
                      {"smc": m["smc"], "pid": m["pid"], "simulation": mi})


def _twmr_verdicts(traj: str, m: dict, mi: dict) -> tuple[list[tuple], list[str]]:
    """The table and the disagreements of one tracking case: the firmware's figures ``m`` and
    the thesis's equations' ``mi`` (per law) against the thesis's statements."""
    from twr.models.drive import LEMNISCATE_HEADING_RAD, LEMNISCATE_PERIOD_S

    _, _, smc_thesis, pid_thesis = TWMR_CASES[traj]
    table = [(f"tracking error at {w:g} s [m]", f"SMC {_fmt(m['smc'][f'error_{w:g}s_m'])}, "
              f"PID {_fmt(m['pid'][f'error_{w:g}s_m'])} (equations: SMC {_fmt(mi['smc'][f'error_{w:g}s_m'])}, "
              f"PID {_fmt(mi['pid'][f'error_{w:g}s_m'])})", "—", "") for w in ERROR_AT_S]
    s_smc, s_pid = m["smc"]["settling_s"], m["pid"]["settling_s"]
    faster = s_smc is not None and (s_pid is None or s_smc < s_pid)
    table.append((f"settling time to {SETTLE_M * 100:g} cm [s], firmware", f"SMC {_fmt(s_smc)}, PID {_fmt(s_pid)}",
                  f"SMC ≈{smc_thesis:g}, PID ≈{pid_thesis:g}; SMC faster",
                  "SMC faster: agrees" if faster else "SMC not faster: **disagrees**"))
    i_smc, i_pid = mi["smc"]["settling_s"], mi["pid"]["settling_s"]
    i_faster = i_smc is not None and (i_pid is None or i_smc < i_pid)
    table.append((f"settling time to {SETTLE_M * 100:g} cm [s], the thesis's equations (kinematic model "
                  "(4.4), perfect actuators)", f"SMC {_fmt(i_smc)}, PID {_fmt(i_pid)}",
                  f"SMC ≈{smc_thesis:g}, PID ≈{pid_thesis:g}; SMC faster",
                  "SMC faster: agrees" if i_faster else "SMC not faster: **disagrees**"))
    over = {law: m[law]["v_overshoot"] for law in m}
    smaller = over["smc"] < over["pid"]
    table.append(("linear-velocity overshoot over v_d",
                  f"SMC {over['smc'] * 100:.0f} %, PID {over['pid'] * 100:.0f} %",
                  *(("PID ≈60 %, SMC smaller (Fig 4.17)",
                     "agrees" if smaller else "SMC overshoots more: **disagrees**")
                    if traj == "circle" else ("—", ""))))
    dis = []
    if traj == "lemniscate":
        dis.append("lemniscate: Case 3 prints θ_d(0) = 1.3963 rad (80°), but the reference (4.52) "
                   f"starts along its tangent, {math.degrees(LEMNISCATE_HEADING_RAD):.1f}°; integrating "
                   "(4.57)-(4.58) from 80° draws another curve, so the reference here follows (4.52) "
                   f"(one whole figure of eight takes {LEMNISCATE_PERIOD_S:.1f} s).")
    if not faster:
        dis.append(f"{traj}: the SMC settles to {SETTLE_M * 100:g} cm in {_fmt(s_smc)} s, the PID baseline "
                   f"in {_fmt(s_pid)} s; the thesis has the SMC faster ({smc_thesis:g} s against "
                   f"{pid_thesis:g} s).")
    if s_smc is not None and not 0.5 * smc_thesis <= s_smc <= 2 * smc_thesis:
        dis.append(f"{traj}: the SMC's settling time {s_smc:.3g} s is not within a factor 2 of the thesis's "
                   f"≈{smc_thesis:g} s.")
    fw_off = not faster or s_smc is None or not 0.5 * smc_thesis <= s_smc <= 2 * smc_thesis
    if not i_faster or i_smc is None or not 0.5 * smc_thesis <= i_smc <= 2 * smc_thesis:
        dis.append(f"{traj}: the thesis's own equations (the kinematic model with perfect actuators) settle "
                   f"the SMC in {_secs(i_smc)} and the PID baseline in {_secs(i_pid)}, against the thesis's "
                   f"≈{smc_thesis:g} s and ≈{pid_thesis:g} s: "
                   + ("the firmware is not what differs." if fw_off else
                      f"the firmware on the virtual robot ({_secs(s_smc)}) is the closer to the thesis."))
    if traj == "circle" and not smaller:
        dis.append(f"circle: the SMC's linear velocity overshoots v_d by {over['smc'] * 100:.0f} %, "
                   f"the PID's by {over['pid'] * 100:.0f} %; the thesis has PID ≈60 % and the SMC "
                   "smaller (its reaching phase, gain ρ = 4 in a boundary layer δ = 0.6, drives the wheels "
                   "hard until σ is small).")
    return table, dis


def balance_experiment(seconds: float, seed: int, work: Path, say) -> Experiment:
    say(f"twip balance, SMC (5.41): {seconds:g} s, and the thesis's simulation")
    s = run_logged("twip", seconds, work / "twip-balance.mcap", seed)
    m = balance_metrics(s)
    sim_t, sim_pitch, sim_duty = thesis_simulation(seconds)
    sim_after = sim_pitch[sim_t >= 3.0]
    m["simulation"] = {"settling_s": settling_time(sim_t, sim_pitch, BALANCE_RAD),
                       "peak_pitch_after_3s_rad": float(np.abs(sim_after).max()),
                       "rms_pitch_3_10s_rad": float(np.sqrt(np.mean(sim_after ** 2))),
                       "peak_duty": float(np.abs(sim_duty).max())}
    sm = m["simulation"]
    ok = m["peak_pitch_after_3s_rad"] is not None and m["peak_pitch_after_3s_rad"] < BALANCE_RAD
    table = [
        (f"settling time to |pitch| < {BALANCE_RAD:g} rad [s]",
         f"{_fmt(m['settling_s'])} (simulation {_fmt(sm['settling_s'])})", "converges (Fig 5.6, 5.9)", ""),
        ("peak |pitch| [rad]", _fmt(m["peak_pitch_rad"]), "starts at 0.4363", ""),
        ("peak |pitch| from 3 s [rad]",
         f"{_fmt(m['peak_pitch_after_3s_rad'])} (simulation {_fmt(sm['peak_pitch_after_3s_rad'])})",
         "uniformly ultimately bounded (Theorem 5.1); experiment consistent with simulation",
         "agrees" if ok else "**disagrees**"),
        ("RMS pitch 3-10 s [rad]",
         f"{_fmt(m['rms_pitch_3_10s_rad'])} (simulation {_fmt(sm['rms_pitch_3_10s_rad'])})",
         "experiment consistent with simulation", ""),
        ("peak PWM [duty, V of 12 V]", f"{m['peak_duty']:.2f}, {m['peak_pwm_v']:.1f} V "
         f"(simulation {sm['peak_duty']:.2f})", "Fig 5.8, 5.11", ""),
    ]
    ideal = balance_ideal(seconds)  # the linear (5.34) under (5.41): printed, and from Table 5.1
    m["equations_5_34"] = {k: pitch_metrics(v["t"], v["pitch"], v["u"]) for k, v in ideal.items()}
    dis = [] if ok else [f"balance: the pitch leaves ±{BALANCE_RAD:g} rad after 3 s "
                         f"(peak {_fmt(m['peak_pitch_after_3s_rad'])} rad), where the simulation "
                         f"stays within {_fmt(sm['peak_pitch_after_3s_rad'])} rad."]
    for name, e in m["equations_5_34"].items():
        held = e["peak_error_after_3s_rad"] is not None and e["peak_error_after_3s_rad"] < BALANCE_RAD
        table.append((f"the thesis's equations, {name}: settling [s], peak |pitch| from 3 s [rad], peak "
                      "torque [N·m]", f"{_fmt(e['settling_s'])}, {_fmt(e['peak_error_after_3s_rad'])}, "
                      f"{e['peak_torque_nm']:.3g}", "converges (Fig 5.6)",
                      "agrees" if held else "**disagrees**"))
        if not held:
            dis.append(f"balance: the thesis's own equations ({name}) do not settle within "
                       f"±{BALANCE_RAD:g} rad from 3 s.")
    st, mo = s["twip_state"], s["motor"]
    pngs = {
        "twip-balance-states.png": figures.figure([
            ("x1 = Ψ_W [rad]", "t [s]", [("wheel angle", st["t"], st["x1"], "C0-")]),
            ("x2 = Ψ̇_W [rad/s]", "t [s]", [("wheel rate", st["t"], st["x2"], "C1-")]),
            ("x3 = θ_p [rad]", "t [s]", [("pitch, firmware (Fig 5.9)", st["t"], st["x3"], "C2-"),
                                         ("pitch, true", s["truth"]["t"], s["truth"]["x3"], "C0-"),
                                         ("pitch, simulation (Fig 5.6)", sim_t, sim_pitch, "k:"),
                                         *[(f"pitch, {k}", v["t"], v["pitch"], st_) for (k, v), st_
                                           in zip(ideal.items(), ("C1--", "C4-."))]]),
            ("x4 = θ̇_p [rad/s]", "t [s]", [("pitch rate", st["t"], st["x4"], "C3-")])],
            "Section 5.5: states under the firmware's SMC (thesis Figs 5.6, 5.9)"),
        "twip-balance-sigma.png": figures.figure([("σ", "t [s]", [("σ (5.18)", st["t"], st["sigma"], "C4-")])],
                                          "sliding variable (thesis Figs 5.7, 5.10: errors)"),
        "twip-balance-control.png": figures.duty_figure(mo, "control signal (thesis Figs 5.8, 5.11)"),
    }
    tr = s["truth"]  # the true state, with the firmware's estimate of the pitch and its law beside it
    csvs = {"twip-balance.csv": figures.csv({**{k: tr[k] for k in ("t", "x1", "x2", "x3", "x4")},
                                             **{f"{k}_firmware" if k == "x3" else k: np.interp(tr["t"], st["t"], st[k])
                                                for k in ("x3", "sigma", "u")}}),
            "twip-balance-duty.csv": figures.csv({"t": mo["t"], "duty": mo["duty_left"]})}
    setup = ("x0 = [0.02, 0, 0.4363, 0] (Section 5.5), Table 5.1, δ = 6.9, 2.2, 13.7, ρ = 5; the "
             "firmware's Mahony attitude from the uncalibrated virtual MPU9250, wheels from the "
             "encoders, against the thesis's simulation (the same SMC fed the true state of (5.1), "
             f"motors without Coulomb friction), and the thesis's equations alone: the linear model "
             f"(5.34) under the law in the form (5.41) with the torque applied exactly, once with the printed "
             f"numbers and once with both recomputed from Table 5.1; {seconds:g} s")
    return Experiment("twip-balance", "Section 5.5: balancing the pendulum", "5.6-5.11", setup, table, dis,
                      pngs, csvs, m)


def slope_experiment(seconds: float, seed: int, work: Path, say) -> Experiment:
    say(f"twip on a 5° slope, SOFC (Chapter 6): {seconds:g} s")
    s = run_logged("twip", seconds, work / "twip-slope-sofc.mcap", seed, controller="sofc",
                   slope_deg=SLOPE_DEG, disturbance=SLOPE_DISTURBANCE)
    m = slope_metrics(s)
    ok = abs(m["final_x2_rad"] - X2D_RAD) < SLOPE_BAND_RAD
    table = [
        ("final x2 (pitch) [rad]",
         f"{m['final_x2_rad']:.4f} (spread {m['final_x2_spread_rad']:.4f} over 1 s)",
         "0.1368 (6.9)", "agrees" if ok else "**disagrees**"),
        (f"settling time to ±{SLOPE_BAND_RAD:g} rad of 0.1368 [s]", _fmt(m["settling_s"]), "Fig 6.3", ""),
        ("peak PWM duty", f"{m['peak_duty']:.2f}", "Fig 6.5", ""),
    ]
    dis = [] if ok else [f"slope: x2 ends at {m['final_x2_rad']:.4f} rad, not 0.1368 ± {SLOPE_BAND_RAD:g}."]
    ideal = slope_ideal(seconds)  # (6.1) with the torque applied exactly: nominal, the thesis's τ_M, τ_W
    m["equations_6_1"] = {k: pitch_metrics(v["t"], v["pitch"], v["u"], X2D_RAD, SLOPE_BAND_RAD)
                          for k, v in ideal.items()}
    for name, e in m["equations_6_1"].items():
        held = abs(e["final_pitch_rad"] - X2D_RAD) < SLOPE_BAND_RAD
        table.append((f"the thesis's equations, {name}: final x2 [rad], settling to ±{SLOPE_BAND_RAD:g} rad "
                      "[s], peak torque [N·m]", f"{e['final_pitch_rad']:.4f}, {_fmt(e['settling_s'])}, "
                      f"{e['peak_torque_nm']:.3g}", "0.1368 (6.9), Fig 6.3", "agrees" if held else "**disagrees**"))
        if not held:
            dis.append(f"slope: the thesis's own equations with its τ_M = 0.6·x2 + 0.3·sgn(y1) and τ_W = "
                       f"0.1·x2 + 0.2·sgn(y2) ({name}) end at x2 = {e['final_pitch_rad']:.4f} rad, not 0.1368: "
                       "τ_W is a torque on the ground the law cannot reject (unmatched), so the pendulum "
                       "comes to rest where n3·sin x2 = c5 + τ_W; within the bounds (6.54)-(6.55) it holds "
                       "0.1368." if name != "nominal" else
                       f"slope: the thesis's own equations (nominal) end at x2 = {e['final_pitch_rad']:.4f} rad.")
    st, mo = s["twip_state"], s["motor"]
    pngs = {
        "twip-slope-outputs.png": figures.figure([
            ("y1 = Ω_W [rad]", "t [s]", [("y1", st["t"], st["x1"], "C0-")]),
            ("y2 = θ_p [rad]", "t [s]", [("y2, firmware", st["t"], st["x3"], "C2-"),
                                         ("y2, true", s["truth"]["t"], s["truth"]["x3"], "C0-"),
                                         ("x2_d = 0.1368", st["t"], np.full(len(st["t"]), X2D_RAD), "k--"),
                                         *[(f"y2, equations: {k}", v["t"], v["pitch"], st_) for (k, v), st_
                                           in zip(ideal.items(), ("C1:", "C4-."))]]),
            ("y3 = θ̇_p [rad/s]", "t [s]", [("y3", st["t"], st["x4"], "C3-")])],
            "Section 6.3: outputs on the 5° slope (thesis Fig 6.3)"),
        "twip-slope-errors.png": figures.figure([("e_y", "t [s]", [
            ("e_y1", st["t"], st["x1"], "C0-"), ("e_y2", st["t"], st["x3"] - X2D_RAD, "C2-"),
            ("e_y3", st["t"], st["x4"], "C3-")])], "error outputs (thesis Fig 6.4)"),
        "twip-slope-control.png": figures.duty_figure(mo, "control signal (thesis Fig 6.5)"),
    }
    tr = s["truth"]  # the true outputs, with the firmware's estimate of the pitch and its law beside them
    csvs = {"twip-slope-sofc.csv": figures.csv({"t": tr["t"], "y1": tr["x1"], "y2": tr["x3"], "y3": tr["x4"],
                                                "wheel_rate": tr["x2"],
                                                **{k: np.interp(tr["t"], st["t"], st[v]) for k, v in
                                                   (("y2_firmware", "x3"), ("sigma", "sigma"), ("u", "u"))}}),
            "twip-slope-duty.csv": figures.csv({"t": mo["t"], "duty": mo["duty_left"]})}
    from twr.models.laws import TwipSofc
    from twr.models.pendulum import TABLE_6_1
    from twr.models.pendulum import SECTION_6_3_X0 as SOFC_X0

    c = TwipSofc()
    setup = (f"α = {SLOPE_DEG:g}°, y0 = [{SOFC_X0[0]:g}, {SOFC_X0[2]:g}, {SOFC_X0[3]:g}], x_d = [0, "
             f"{X2D_RAD:g}, 0] (Section 6.3); the robot of Table 6.1 (c_b {TABLE_6_1.c_b:g}, c_r "
             f"{TABLE_6_1.c_r:g}); K1 = {c.K1:g}, K2 = {c.K2:g}, T (6.56), L_ζ1 {c.L_zeta:g}, L_ξ1 "
             f"{c.L_xi:g}, δ {c.delta:g}, ρ {c.rho:g}, boundary layer {c.eps:g}; matched and unmatched "
             f"disturbances at {SLOPE_DISTURBANCE:g} of their bounds (6.54)-(6.55) (the thesis's own "
             f"τ_M, τ_W exceed them); {seconds:g} s; beside it the thesis's equations alone: (6.1) under the "
             "SOFC with the torque applied exactly, without disturbances and with the thesis's own τ_M, τ_W")
    return Experiment("twip-slope", "Section 6.3: the static output feedback SMC on a slope", "6.3-6.5",
                      setup, table, dis, pngs, csvs, m)
