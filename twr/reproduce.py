"""``twr reproduce thesis``: the thesis's experiments on the virtual robots, in one report.

Each experiment runs a virtual device in-process (``twr sim``'s firmware and physics, no
pacing), logs everything it streams to ``DIR/<experiment>.mcap`` exactly as ``twr log``
would, and measures its figures from that telemetry — the numbers a user with the real
robot and a logger would get:

* Chapter 4, Cases 1-3 (line, circle, lemniscate (4.50)-(4.58)): the twmr's tracking SMC
  (4.41) against the PID baseline (``twr sim twmr --controller pid``), both through the
  Due's wheel PIDs, from the initial postures of Section 4.5.1 (Figs 4.6-4.23);
* Section 5.5: the twip's SMC (5.41) through its firmware from x0 = [0.02, 0, 0.4363, 0]
  (Figs 5.6-5.11);
* Section 6.3: the Chapter 6 static output feedback SMC on the 5° slope from
  y0 = [0.2, 0.3142, 0] under matched and unmatched disturbances (Figs 6.3-6.5).

The report (``report.html``, self-contained; ``report.md``) puts every measured number
beside what the thesis states and says where they disagree; ``DIR/<figure>.csv`` holds
each figure's data, ``reproduce.json`` the numbers.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .common.errors import UserError
from .common.files import atomic_write, check_output_dir, new_dir, publish_dir
from .common.reporting import png_bytes, pyplot

CHUNK_S = 0.05  # device time per step of the run loop (as `twr sim --fast` hands out)
SETTLE_M = 0.02  # tracking error band for the twmr's settling time [m]
BALANCE_RAD = 0.05  # pitch band for the twip's settling time [rad]
SLOPE_BAND_RAD = 0.01  # band around x2_d for the slope case [rad]
X2D_RAD = 0.1368  # (6.9) for 5°, Section 6.3
ERROR_AT_S = (2.0, 5.0, 10.0)  # the twmr's tracking error is reported at these times [s]
LAW_STYLE = {"smc": "C0-", "pid": "C3-"}  # line styles of the twmr's two laws
SUPPLY_V = 12.0  # the motors' supply: PWM duty 1 is this many volts
SLOPE_DEG, SLOPE_DISTURBANCE = 5.0, 0.5  # Section 6.3's slope; disturbances at half their bounds

# experiment -> (full, quick) device seconds
DURATIONS = {"line": (20.0, 12.0), "circle": (20.0, 12.0), "lemniscate": (63.0, 25.0),  # 20π s: a cycle
             "balance": (10.0, 6.0), "slope": (10.0, 6.0)}
TWMR_CASES = {  # trajectory -> (case, figures, thesis's settling statements SMC, PID [s])
    "line": ("Case 1: line (4.50)", "4.6-4.11", 4.0, 8.0),
    "circle": ("Case 2: circle (4.51)", "4.12-4.17", 2.0, 7.0),
    "lemniscate": ("Case 3: lemniscate (4.52), (4.57)-(4.58)", "4.18-4.23", 3.0, 20.0),
}
RATES = {"twmr": {"twmr_pose": 50, "encoders": 20, "motor": 20, "attitude": 10, "heartbeat": 1,
                  "device_stats": 1},
         "twip": {"twip_state": 100, "attitude": 20, "encoders": 20, "motor": 50, "system": 10,
                  "heartbeat": 1, "device_stats": 1}}


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        description="Run the thesis's experiments on the virtual robots (twmr SMC against the "
                    "PID baseline on line, circle and lemniscate; twip balance; the Chapter 6 "
                    "controller on a 5° slope) and write one self-contained HTML report with "
                    "each measured number beside the thesis's, the MCAP logs and every "
                    "figure's data as CSV.")
    p.add_argument("what", choices=("thesis",), help="what to reproduce")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="report folder (created, or replaced as a whole when it holds an "
                        "earlier reproduction)")
    p.add_argument("--quick", action="store_true",
                   help="shortened runs (12-25 s tracking, 6 s pendulum), for tests")
    p.add_argument("--seed", type=int, default=1, help="seed of the virtual robots' sensor errors")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.set_defaults(func=cmd_reproduce)


# ------------------------------------------------------------------------ running

Series = dict[str, dict[str, np.ndarray]]  # message -> {"t": device s, field: values}


def run_logged(kind: str, seconds: float, log_path: Path, seed: int, **device) -> Series:
    """Run a virtual ``kind`` for ``seconds`` of device time, log its stream to
    ``log_path`` (MCAP, as ``twr log`` writes it) and return what it streamed: per
    message, device time [s] and each numeric field."""
    from .link.decoder import Decoder
    from .link.mcaplog import McapLog
    from .sim_devices.device import Device

    dev = Device(kind, seed=seed, rates=dict(RATES[kind]), **device)
    dec = Decoder()
    rows: dict[str, list] = {}
    t0_ns = time.time_ns()
    log = McapLog(log_path, kind, {"source": f"twr reproduce: virtual {kind}", "seed": seed, **device})
    try:
        for _ in range(round(seconds / CHUNK_S)):
            data = b"".join(frame for _, frame in dev.advance(CHUNK_S))
            now_ns = t0_ns + int(dev.t * 1e9)
            log.raw(data, now_ns)
            for m in dec.feed(data):
                log.add(m, m.t_us, now_ns, t0_ns + m.t_us * 1000)
                rows.setdefault(m.name, []).append((m.t_us / 1e6, m.fields))
            log.tick(now_ns)
        log.stats(dec.stats, now_ns)
    finally:
        log.close()
    out: Series = {}
    for name, items in rows.items():
        keys = [k for k, v in items[0][1].items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
        out[name] = {"t": np.array([t for t, _ in items]),
                     **{k: np.array([f[k] for _, f in items], float) for k in keys}}
    return out


# ------------------------------------------------------------------------ measuring

def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """First time after which ``err`` stays within ``band``; None if it never does."""
    outside = np.nonzero(np.abs(err) > band)[0]
    if not len(outside):
        return float(t[0])
    if outside[-1] == len(err) - 1:
        return None
    return float(t[outside[-1] + 1])


def at(t: np.ndarray, y: np.ndarray, when: float) -> float | None:
    return float(np.interp(when, t, y)) if t[0] <= when <= t[-1] else None


def twmr_metrics(s: Series) -> dict:
    p = s["twmr_pose"]
    err = np.hypot(p["x"] - p["x_d"], p["y"] - p["y_d"])
    v_over = float(np.max(p["v"] - p["v_d"]) / np.max(p["v_d"]))
    return {**{f"error_{w:g}s_m": at(p["t"], err, w) for w in ERROR_AT_S},
            "settling_s": settling_time(p["t"], err, SETTLE_M), "v_overshoot": v_over,
            "final_error_m": float(err[-1])}


def balance_metrics(s: Series) -> dict:
    st = s["twip_state"]
    t, pitch = st["t"], st["x3"]
    after, window = pitch[t >= 3.0], pitch[(t >= 3.0) & (t <= 10.0)]
    duty = float(np.abs(s["motor"]["duty_left"]).max())
    return {"settling_s": settling_time(t, pitch, BALANCE_RAD),
            "peak_pitch_rad": float(np.abs(pitch).max()),
            "peak_pitch_after_3s_rad": float(np.abs(after).max()) if len(after) else None,
            "rms_pitch_3_10s_rad": float(np.sqrt(np.mean(window ** 2))) if len(window) else None,
            "peak_duty": duty, "peak_pwm_v": duty * SUPPLY_V}


def slope_metrics(s: Series) -> dict:
    st = s["twip_state"]
    t, pitch = st["t"], st["x3"]
    last = pitch[t >= t[-1] - 1.0]
    return {"final_x2_rad": float(last.mean()), "final_x2_spread_rad": float(np.ptp(last)),
            "settling_s": settling_time(t, pitch - X2D_RAD, SLOPE_BAND_RAD),
            "peak_duty": float(np.abs(s["motor"]["duty_left"]).max())}


# ------------------------------------------------------------------------ figures

def _figure(panels: list[tuple[str, str, list[tuple[str, np.ndarray, np.ndarray, str]]]],
            title: str, equal: bool = False) -> bytes:
    """One PNG: ``panels`` of (ylabel, xlabel, [(label, x, y, style)]); ``equal``: the same
    scale on both axes (a path in the plane)."""
    plt = pyplot()

    fig, axes = plt.subplots(len(panels), 1, figsize=(8.5, 2.3 * len(panels) + 0.6), squeeze=False)
    for ax, (ylabel, xlabel, traces) in zip(axes[:, 0], panels):
        for label, x, y, style in traces:
            ax.plot(x, y, style, lw=1.0, label=label)
        ax.set_ylabel(ylabel)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        if equal:
            ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return png_bytes(fig, dpi=90)


def _duty_figure(motor: dict[str, np.ndarray], title: str) -> bytes:
    """The control signal as the thesis plots it: the PWM duty of the 12 V supply."""
    trace = (f"PWM duty ({SUPPLY_V:g} V)", motor["t"], motor["duty_left"], "C0-")
    return _figure([("duty", "t [s]", [trace])], title)


def _csv(columns: dict[str, np.ndarray]) -> bytes:
    names = list(columns)
    n = max(len(v) for v in columns.values())
    lines = [",".join(names)]
    for i in range(n):
        lines.append(",".join(f"{columns[k][i]:.6g}" if i < len(columns[k]) else "" for k in names))
    return ("\n".join(lines) + "\n").encode()


# ------------------------------------------------------------------------ experiments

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


def twmr_experiment(traj: str, seconds: float, seed: int, work: Path, say) -> Experiment:
    from .sim_devices.robots import LEMNISCATE_HEADING_RAD, LEMNISCATE_PERIOD_S, TRAJECTORIES

    case, figs, smc_thesis, pid_thesis = TWMR_CASES[traj]
    runs = {}
    for law in ("smc", "pid"):
        say(f"twmr {traj}, {law.upper()}: {seconds:g} s")
        runs[law] = run_logged("twmr", seconds, work / f"twmr-{traj}-{law}.mcap", seed,
                               trajectory=traj, controller=law)
    m = {law: twmr_metrics(s) for law, s in runs.items()}
    qd0, q0 = TRAJECTORIES[traj]
    table = [(f"tracking error at {w:g} s [m]", f"SMC {_fmt(m['smc'][f'error_{w:g}s_m'])}, "
              f"PID {_fmt(m['pid'][f'error_{w:g}s_m'])}", "—", "") for w in ERROR_AT_S]
    s_smc, s_pid = m["smc"]["settling_s"], m["pid"]["settling_s"]
    faster = s_smc is not None and (s_pid is None or s_smc < s_pid)
    table.append((f"settling time to {SETTLE_M * 100:g} cm [s]", f"SMC {_fmt(s_smc)}, PID {_fmt(s_pid)}",
                  f"SMC ≈{smc_thesis:g}, PID ≈{pid_thesis:g}; SMC faster",
                  "SMC faster: agrees" if faster else "SMC not faster: **disagrees**"))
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
    if traj == "circle" and not smaller:
        dis.append(f"circle: the SMC's linear velocity overshoots v_d by {over['smc'] * 100:.0f} %, "
                   f"the PID's by {over['pid'] * 100:.0f} %; the thesis has PID ≈60 % and the SMC "
                   "smaller (its reaching phase, gain ρ = 4 in a boundary layer δ = 0.6, drives the wheels "
                   "hard until σ is small).")
    pose = {law: runs[law]["twmr_pose"] for law in runs}
    ref = pose["smc"]
    err = {law: np.hypot(p["x"] - p["x_d"], p["y"] - p["y_d"]) for law, p in pose.items()}
    pngs = {
        f"twmr-{traj}-path.png": _figure([("y [m]", "x [m]", [
            ("reference", ref["x_d"], ref["y_d"], "k--"),
            *[(law.upper(), p["x"], p["y"], LAW_STYLE[law]) for law, p in pose.items()]])],
            f"{case}: motion in the plane (thesis Fig {figs.split('-')[0]})", equal=True),
        f"twmr-{traj}-errors.png": _figure([
            ("|position error| [m]", "t [s]", [(law.upper(), p["t"], err[law], LAW_STYLE[law])
                                              for law, p in pose.items()]),
            ("θ_d − θ [rad]", "t [s]", [
                (law.upper(), p["t"], np.angle(np.exp(1j * (p["theta_d"] - p["theta"]))), LAW_STYLE[law])
                for law, p in pose.items()])],
            f"{case}: tracking errors"),
        f"twmr-{traj}-control.png": _figure([
            ("v [m/s]", "t [s]", [("v_d", ref["t"], ref["v_d"], "k--")] + [
                (law.upper(), p["t"], p["v"], LAW_STYLE[law]) for law, p in pose.items()]),
            ("ω [rad/s]", "t [s]", [("ω_d", ref["t"], ref["omega_d"], "k--")] + [
                (law.upper(), p["t"], p["omega"], LAW_STYLE[law]) for law, p in pose.items()])],
            f"{case}: control signals (linear and angular velocity)"),
    }
    csvs = {f"twmr-{traj}-{law}.csv": _csv({k: p[k] for k in ("t", "x", "y", "theta", "x_d", "y_d", "theta_d",
                                                                "v", "omega", "v_d", "omega_d")})
            for law, p in pose.items()}
    setup = (f"q_d(0) = {list(qd0)}, q(0) = {list(q0)} (Section 4.5.1); Table 4.1 gains; "
             f"{seconds:g} s; the PID baseline is `--controller pid` (Kanayama-structured PI on each "
             "posture error, critically damped at 1 rad/s for v_d = 0.2 m/s); errors as the firmware "
             "streams them (`twmr_pose`, encoder odometry and gyrodometry heading)")
    return Experiment(f"twmr-{traj}", f"Chapter 4, {case}", figs, setup, table, dis, pngs, csvs,
                      {"smc": m["smc"], "pid": m["pid"]})


def thesis_simulation(seconds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, pitch, duty) of Section 5.5.1's simulation: the model (5.1) under the SMC fed the
    true state, through motors without Coulomb friction."""
    from .sim_devices.motor import MotorParams
    from .sim_devices.robots import Twip, TwipSmc, torque_to_duty

    plant = Twip(motor=MotorParams(T_c=0.0), x0=(0.02, 0.0, 0.4363, 0.0))
    smc = TwipSmc(plant.p)
    t, pitch, duty = [], [], []
    d = 0.0
    for k in range(round(seconds / 1e-3)):
        if k % 10 == 0:  # the 10 ms control task
            u, _ = smc(plant.x)
            d = torque_to_duty(u, plant.x[1] - plant.x[3], plant.motor_params)
            t.append(k * 1e-3)
            pitch.append(plant.x[2])
            duty.append(d)
        plant.step((d, d), 1e-3)
    return np.array(t), np.array(pitch), np.array(duty)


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
    dis = [] if ok else [f"balance: the pitch leaves ±{BALANCE_RAD:g} rad after 3 s "
                         f"(peak {_fmt(m['peak_pitch_after_3s_rad'])} rad), where the simulation "
                         f"stays within {_fmt(sm['peak_pitch_after_3s_rad'])} rad."]
    st, mo = s["twip_state"], s["motor"]
    pngs = {
        "twip-balance-states.png": _figure([
            ("x1 = Ψ_W [rad]", "t [s]", [("wheel angle", st["t"], st["x1"], "C0-")]),
            ("x2 = Ψ̇_W [rad/s]", "t [s]", [("wheel rate", st["t"], st["x2"], "C1-")]),
            ("x3 = θ_p [rad]", "t [s]", [("pitch, firmware (Fig 5.9)", st["t"], st["x3"], "C2-"),
                                         ("pitch, simulation (Fig 5.6)", sim_t, sim_pitch, "k:")]),
            ("x4 = θ̇_p [rad/s]", "t [s]", [("pitch rate", st["t"], st["x4"], "C3-")])],
            "Section 5.5: states under the firmware's SMC (thesis Figs 5.6, 5.9)"),
        "twip-balance-sigma.png": _figure([("σ", "t [s]", [("σ (5.18)", st["t"], st["sigma"], "C4-")])],
                                          "sliding variable (thesis Figs 5.7, 5.10: errors)"),
        "twip-balance-control.png": _duty_figure(mo, "control signal (thesis Figs 5.8, 5.11)"),
    }
    csvs = {"twip-balance.csv": _csv({k: st[k] for k in ("t", "x1", "x2", "x3", "x4", "sigma", "u")}),
            "twip-balance-duty.csv": _csv({"t": mo["t"], "duty": mo["duty_left"]})}
    setup = ("x0 = [0.02, 0, 0.4363, 0] (Section 5.5), Table 5.1, δ = 6.9, 2.2, 13.7, ρ = 5; the "
             "firmware's Mahony attitude from the uncalibrated virtual MPU9250, wheels from the "
             "encoders, against the thesis's simulation (the same SMC fed the true state of (5.1), "
             f"motors without Coulomb friction); {seconds:g} s")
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
    st, mo = s["twip_state"], s["motor"]
    pngs = {
        "twip-slope-outputs.png": _figure([
            ("y1 = Ω_W [rad]", "t [s]", [("y1", st["t"], st["x1"], "C0-")]),
            ("y2 = θ_p [rad]", "t [s]", [("y2", st["t"], st["x3"], "C2-"),
                                         ("x2_d = 0.1368", st["t"], np.full(len(st["t"]), X2D_RAD), "k--")]),
            ("y3 = θ̇_p [rad/s]", "t [s]", [("y3", st["t"], st["x4"], "C3-")])],
            "Section 6.3: outputs on the 5° slope (thesis Fig 6.3)"),
        "twip-slope-errors.png": _figure([("e_y", "t [s]", [
            ("e_y1", st["t"], st["x1"], "C0-"), ("e_y2", st["t"], st["x3"] - X2D_RAD, "C2-"),
            ("e_y3", st["t"], st["x4"], "C3-")])], "error outputs (thesis Fig 6.4)"),
        "twip-slope-control.png": _duty_figure(mo, "control signal (thesis Fig 6.5)"),
    }
    csvs = {"twip-slope-sofc.csv": _csv({"t": st["t"], "y1": st["x1"], "y2": st["x3"], "y3": st["x4"],
                                         "wheel_rate": st["x2"], "sigma": st["sigma"], "u": st["u"]}),
            "twip-slope-duty.csv": _csv({"t": mo["t"], "duty": mo["duty_left"]})}
    from .sim_devices.robots import SOFC_X0, TABLE_6_1, TwipSofc

    c = TwipSofc()
    setup = (f"α = {SLOPE_DEG:g}°, y0 = [{SOFC_X0[0]:g}, {SOFC_X0[2]:g}, {SOFC_X0[3]:g}], x_d = [0, "
             f"{X2D_RAD:g}, 0] (Section 6.3); the robot of Table 6.1 (c_b {TABLE_6_1.c_b:g}, c_r "
             f"{TABLE_6_1.c_r:g}); K1 = {c.K1:g}, K2 = {c.K2:g}, T (6.56), L_ζ1 {c.L_zeta:g}, L_ξ1 "
             f"{c.L_xi:g}, δ {c.delta:g}, ρ {c.rho:g}, boundary layer {c.eps:g}; matched and unmatched "
             f"disturbances at {SLOPE_DISTURBANCE:g} of their bounds (6.54)-(6.55) (the thesis's own "
             f"τ_M, τ_W exceed them); {seconds:g} s")
    return Experiment("twip-slope", "Section 6.3: the static output feedback SMC on a slope", "6.3-6.5",
                      setup, table, dis, pngs, csvs, m)


# ------------------------------------------------------------------------ report

def _text(text) -> str:
    """Markdown of plain text: _ (x_d, τ_M) is not emphasis, except inside `code`."""
    parts = str(text).split("`")
    return "`".join(p if i % 2 else p.replace("_", "\\_") for i, p in enumerate(parts))


def _cell(text) -> str:
    """A table cell: a | inside it (|pitch|) would end the cell."""
    return _text(text).replace("|", "\\|")


def report_markdown(exps: list[Experiment], quick: bool, seed: int, seconds_wall: float) -> str:
    lines = ["# The thesis on the virtual robots", "",
             f"`twr reproduce thesis{' --quick' if quick else ''} --seed {seed}`: every experiment below ran "
             "on twr's virtual devices (firmware, sensors and physics of `twr sim`) in "
             f"{seconds_wall:.0f} s; "
             "each number was measured from the telemetry the device streamed, logged beside this report "
             "as MCAP.", ""]
    dis = [d for e in exps for d in e.disagreements]
    lines += ["## Where the virtual robots disagree with the thesis", ""]
    lines += ([f"* {_text(d)}" for d in dis] if dis
              else ["Nowhere: every number agrees with the thesis's statement."])
    lines.append("")
    for e in exps:
        lines += [f"## {e.title} (thesis Figs {e.figures})", "", f"Setup: {_text(e.setup)}.", "",
                  "| measured | virtual robot | thesis | verdict |", "|---|---|---|---|",
                  *["| " + " | ".join(_cell(c) for c in row) + " |" for row in e.table], ""]
        lines += [f"![{name}]({name})" for name in e.pngs] + [""]
    lines += ["## Files", "", ("* `<experiment>.mcap`: everything each virtual device streamed "
                               "(open in Foxglove, or `twr export FILE --csv DIR`)"),
              "* `<figure>.csv`: the data of each figure; `reproduce.json`: the numbers", ""]
    return "\n".join(lines)


def reproduce(out: Path, quick: bool = False, seed: int = 1, say=lambda msg: None) -> dict:
    """Run every experiment and publish the report folder ``out`` as a whole."""
    from .common.reporting import html_from_markdown

    pick = 1 if quick else 0
    start = time.monotonic()
    work = new_dir(out)
    try:
        exps = [twmr_experiment(traj, DURATIONS[traj][pick], seed, work, say) for traj in TWMR_CASES]
        exps.append(balance_experiment(DURATIONS["balance"][pick], seed, work, say))
        exps.append(slope_experiment(DURATIONS["slope"][pick], seed, work, say))
        figures = {k: v for e in exps for k, v in e.pngs.items()}
        md = report_markdown(exps, quick, seed, time.monotonic() - start)
        numbers = {"quick": quick, "seed": seed, "experiments": {e.key: e.numbers for e in exps},
                   "disagreements": [d for e in exps for d in e.disagreements]}
        files = {"report.md": md.encode(),
                 "report.html": html_from_markdown(md, figures, "twr reproduce thesis").encode(),
                 "reproduce.json": json.dumps(numbers, indent=1).encode(), **figures,
                 **{k: v for e in exps for k, v in e.csvs.items()}}
        for name, data in files.items():
            atomic_write(work / name, data)
        publish_dir(work, out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return numbers


def cmd_reproduce(args) -> int:
    out = Path(args.out)
    check_output_dir(out, overwrite=args.force)
    if args.seed < 0:
        raise UserError(f"--seed {args.seed}: give a non-negative whole number")

    def say(msg: str) -> None:
        print(f"twr reproduce: {msg}", file=sys.stderr, flush=True)

    numbers = reproduce(out, args.quick, args.seed, say)  # SIGTERM arrives as Ctrl-C (twr.cli)
    n = len(numbers["disagreements"])
    print(f"{out / 'report.html'}: {len(numbers['experiments'])} experiments, "
          f"{n} disagreement{'s' if n != 1 else ''} with the thesis"
          + ("" if not n else ": " + "; ".join(d.split(':')[0] for d in numbers["disagreements"])))
    return 0
