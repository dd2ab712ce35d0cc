"""``twr design wheel-pid`` and ``twr design twip``."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path


from twr.common.errors import UserError
from twr.common.files import atomic_write, check_output_dir, new_dir, publish_dir

from . import design
from twr.common.reporting import json_default, png_bytes, pyplot


def register(sub) -> None:
    p = sub.add_parser("design", description="Turn identified parameters into controller gains "
                                             "(set_gains fields) with a report; optionally upload them.")
    dsub = p.add_subparsers(dest="what", required=True, metavar="wheel-pid|twip|upload")

    def common(q):
        q.add_argument("--motor", type=Path, required=True, metavar="params.json",
                       help="the identified motor: params.json of `twr identify motor` (output shaft)")
        q.add_argument("--out", type=Path, required=True, metavar="DIR",
                       help="folder for gains.json, design.json and the report (a new folder, or "
                            "an old one replaced as a whole with --force)")
        q.add_argument("--force", action="store_true", help="replace DIR if it exists")
        q.add_argument("--upload", metavar="PORT",
                       help="send the gains with set_gains, run the robot, log it to DIR/upload.mcap "
                            "and say whether it balanced / tracks")
        q.add_argument("--seconds", type=float, metavar="S",
                       help="device time to run after the upload (default 5 s twip, 12 s twmr)")
        q.add_argument("--baud", type=int, default=115200, help="serial baud rate for --upload")

    q = dsub.add_parser("upload", help="upload a gains.json written earlier, run the robot and judge it",
                        description="Send GAINS.json (of `twr design twip|wheel-pid`) to the robot on "
                                    "PORT with set_gains, run it, log the run to MCAP and say whether "
                                    "it balanced / tracks, without designing again.")
    q.add_argument("gains", type=Path, metavar="GAINS.json", help="gains.json of an earlier design")
    q.add_argument("port", help="port string of the robot, e.g. sim:twip?hold=1")
    q.add_argument("--log", type=Path, metavar="FILE.mcap",
                   help="where to log the run (default: upload.mcap beside GAINS.json)")
    q.add_argument("--seconds", type=float, metavar="S",
                   help="device time to run (default 5 s twip, 12 s twmr)")
    q.add_argument("--baud", type=int, default=115200, help="serial baud rate")
    q.add_argument("--force", action="store_true", help="replace the log if it exists")
    q.set_defaults(func=cmd_upload)

    q = dsub.add_parser("wheel-pid", help="the differential-drive robot's wheel-speed PID",
                        description="Wheel-velocity PID of the Due robot (12-bit PWM counts per rad/s) "
                                    "by pole placement on the identified motor, with the feedforward.")
    common(q)
    q.add_argument("--bandwidth", type=float, default=4.0, metavar="HZ",
                   help="closed-loop bandwidth (the error's fast pole at −2π·HZ, the integral's at a "
                        "tenth; default 4 Hz)")
    q.add_argument("--period", type=float, default=0.01, metavar="S", help="control period (default 0.01 s)")
    q.add_argument("--robot-mass", type=float, default=0.674, metavar="KG",
                   help="the robot's mass, shared by the two wheels (default 0.674 kg, Section 4.4)")
    q.add_argument("--wheel-diameter", type=float, default=0.12, metavar="M",
                   help="wheel diameter (default 0.12 m, Table 4.1)")
    q.set_defaults(func=cmd_wheel_pid)

    q = dsub.add_parser("twip", help="the pendulum's sliding surface and law, LQR beside it",
                        description="The pendulum's linearised model (5.34) from the robot file and "
                                    "the motor, the regular form (5.37), the sliding surface (5.36) "
                                    "from reduced-order poles and the law (5.41); an LQR for comparison.")
    common(q)
    q.add_argument("--robot", type=Path, metavar="robot.toml",
                   help="robot parameters (body_mass_kg, wheel_mass_kg, wheel_radius_m, cog_height_m, "
                        "wheel_inertia_kgm2, body_pitch_inertia_kgm2; default Table 5.1)")
    q.add_argument("--poles", metavar="P1,P2,P3",
                   help="reduced-order sliding poles [1/s], e.g. -4,-5,-6 or -3+2j,-3-2j,-8; "
                        "'thesis': those of the thesis's δ = 6.9, 2.2, 13.7 (a lightly damped pair, "
                        "−2.09±6.87j); default -3,-4,-5")
    q.add_argument("--rho", type=float, default=design.THESIS_RHO, help="reaching gain ρ (default 5)")
    q.set_defaults(func=cmd_twip)


def _poles(text: str | None):
    if text is None:
        return "default"
    if text.strip() in ("default", "thesis"):
        return text.strip()
    try:
        return [complex(p.strip().replace("i", "j")) for p in text.split(",") if p.strip()]
    except ValueError:
        raise UserError(f"--poles {text}: give three numbers separated by commas, e.g. -4,-5,-6") from None


def _publish(out: Path, files: dict[str, bytes]) -> None:
    tmp = new_dir(out)
    for name, data in files.items():
        atomic_write(tmp / name, data)
    publish_dir(tmp, out)


def _public(d):
    return {k: v for k, v in d.items() if not k.startswith("_")}


def _figure(traces: dict, title: str, ylabel: str, key: str, bound: float | None = None,
            reference: float | None = None) -> bytes:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(8, 3.6))
    for name, tr in traces.items():
        ax.plot(tr["t"], tr[key], lw=1.2, label=name)
    if bound is not None:
        for i, b in enumerate((bound, -bound)):
            ax.axhline(b, color="k", lw=0.5, ls="--", label=f"±{bound:g} bound" if not i else None)
    if reference is not None:
        ax.axhline(reference, color="k", lw=0.8, ls=":", label=f"reference {reference:.3g}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return png_bytes(fig)


def _html(md: str, figures: dict[str, bytes]) -> str:
    from twr.common.reporting import html_from_markdown

    return html_from_markdown(md, figures, "Controller design")


def _upload(args, out: Path, gains: dict) -> int:
    from .upload import upload_and_run

    res = upload_and_run(args.upload, gains, out / "upload.mcap", args.seconds, args.baud)
    atomic_write(out / "upload.json", json.dumps({"ack": res.ack, "verdict": res.verdict, "ok": res.ok,
                                                  "figure": res.figure, "seconds": res.seconds},
                                                 indent=1).encode())
    print(res.line())
    return 0 if res.ok else 1


# ---------------------------------------------------------------- upload

def cmd_upload(args) -> int:
    from twr.common.files import check_output_file

    from .upload import load_gains, upload_and_run

    gains = load_gains(args.gains)
    log = args.log or args.gains.parent / "upload.mcap"
    check_output_file(log, "--log", overwrite=args.force)
    res = upload_and_run(args.port, gains, log, args.seconds, args.baud)
    print(res.line())
    return 0 if res.ok else 1


# ---------------------------------------------------------------- wheel-pid

def _warned(md: list[str], warnings: list[str], failure: str | None = None) -> list[str]:
    """The report with its failure and warnings first; each warning also on stderr (the
    failure leaves as the command's error line)."""
    for w in warnings:
        print(f"twr design: warning: {w}", file=sys.stderr)
    top = ([f"**Failed:** {failure}; no gains.json written."] if failure else []) + \
        [f"**Warning:** {w}" for w in warnings]
    return md[:2] + top + ([""] if top else []) + md[2:]


def cmd_wheel_pid(args) -> int:
    check_output_dir(args.out, overwrite=args.force)
    for flag, v in (("--robot-mass", args.robot_mass), ("--wheel-diameter", args.wheel_diameter)):
        if not (v > 0 and math.isfinite(v)):
            raise UserError(f"{flag} {v}: give a positive number")
    motor = design.load_motor(args.motor)
    load = 0.5 * args.robot_mass * (args.wheel_diameter / 2) ** 2
    d = design.design_wheel_pid(motor, args.bandwidth, args.period, wheel_load_kgm2=load)
    d["wheel_load_kgm2"] = load
    g, m, s = d["gains"], d["model"], d["step"]
    settling = (f"2 % settling {s['settling_s_2pct']:.3f} s" if s["settling_s_2pct"] is not None
                else f"did not settle within {s['seconds']:g} s")
    png = _figure({"wheel speed": d["_traces"]}, f"Closed-loop step at {args.bandwidth:g} Hz "
                  f"(overshoot {s['overshoot'] * 100:.1f} %, {settling})", "ω [rad/s]", "omega",
                  reference=s["target_rad_s"])
    md = "\n".join(_warned([
        "# Wheel-speed PID design", "",
        f"Motor: {args.motor} (output shaft). Plant: ω' = (V − k_s·sgn ω − k_v·ω)/k_a with "
        f"k_s {m['k_s']:.4g} V, k_v {m['k_v']:.4g} V·s/rad, k_a {m['k_a']:.4g} V·s²/rad (the motor's "
        f"plus the wheel's share of the robot, {load:.4g} kg·m²); open-loop pole "
        f"{m['open_loop_pole_hz']:.2f} Hz.", "",
        f"Pole placement: the error's poles at −2π·{args.bandwidth:g} Hz and a tenth of it (the integral; "
        f"the feedforward carries the steady state), control period {args.period:g} s.", "",
        "| gain | value | unit |", "|---|---:|---|",
        f"| kp | {g['kp']:.4g} | PWM counts (of {design.PWM_FULL}) per rad/s |",
        f"| ki | {g['ki']:.4g} | PWM counts per rad |",
        f"| kd | {g['kd']:.4g} | PWM counts per rad/s² (a first-order plant needs none) |", "",
        f"Feedforward: duty = {d['feedforward']['k_s_duty']:.4g}·sgn(ω_ref) + "
        f"{d['feedforward']['k_v_duty']:.4g}·ω_ref.", "",
        f"Simulated step to {s['target_rad_s']:.3g} rad/s: overshoot {s['overshoot'] * 100:.2f} %, "
        f"{settling}, duty saturated in {s['saturated_updates']} of {s['updates']} updates.", "",
        "![step](step.png)", ""], d["warnings"]))
    _publish(args.out, {"gains.json": json.dumps(g, indent=1).encode(),
                        "design.json": json.dumps(_public(d), indent=1, default=json_default).encode(),
                        "report.md": md.encode(), "step.png": png,
                        "report.html": _html(md, {"step.png": png}).encode()})
    print(f"wheel PID: kp {g['kp']:.4g}, ki {g['ki']:.4g}, kd {g['kd']:.4g} (12-bit PWM counts per rad/s); "
          f"step overshoot {s['overshoot'] * 100:.1f} %, {settling}, duty saturated in "
          f"{s['saturated_updates']} of {s['updates']} updates; {args.out / 'gains.json'}")
    if s["settling_s_2pct"] is None:
        return 1  # the gains are written, the report says why they are not to be trusted
    return _upload(args, args.out, g) if args.upload else 0


# ---------------------------------------------------------------- twip

def _matrix(rows) -> list[str]:
    out = ["| | 1 | 2 | 3 | 4 |", "|---|---:|---:|---:|---:|"]
    for i, r in enumerate(rows):
        out.append(f"| {i + 1} | " + " | ".join(f"{v:.4f}" for v in r) + " |")
    return out


def cmd_twip(args) -> int:
    check_output_dir(args.out, overwrite=args.force)
    if not (args.rho > 0 and math.isfinite(args.rho)):
        raise UserError(f"--rho {args.rho}: the reaching gain must be positive")
    robot, given = design.load_robot_fields(args.robot)
    motor = design.load_motor(args.motor)
    robot, warnings = design.robot_with_motor(robot, motor, "wheel_inertia_kgm2" in given)
    d = design.design_twip(robot, motor, _poles(args.poles), args.rho)
    failure = design.twip_failure(d["_traces"]["smc"])
    d["warnings"], d["failure"] = warnings, failure
    rec = design.reconcile_5_34()
    d["reconcile_5_34"] = rec
    g = d["gains"]
    png = _figure({"SMC (5.29)": d["_traces"]["smc"], "LQR": d["_traces"]["lqr"]},
                  "Pitch from 0.4363 rad on the nonlinear model (5.1) through the motors (±0.05 rad dashed)",
                  "θ_p [rad]", "pitch", bound=0.05)
    cmp = d["model"]["compare_5_34"]
    law = d["law_5_41"]
    sims = d["simulation"]
    best = rec[1]
    md = "\n".join(_warned([
        "# Pendulum controller design (Chapter 5)", "",
        f"Robot: {args.robot or 'Table 5.1'}; motor: {args.motor}; the wheel's inertia "
        f"{robot.wheel_inertia_kgm2:.4g} kg·m² ({'the robot file' if 'wheel_inertia_kgm2' in given else 'the motor' + chr(39) + 's J_M'}). "
        "n1…n4 of (5.2): " + ", ".join(f"{v:.6g}" for v in d["n"]) + ".", "",
        "## Linearised model (5.7)–(5.8) beside (5.34)", "",
        "| entry | here | (5.34) | difference |", "|---|---:|---:|---:|",
        *[f"| {k} | {v['here']:.4f} | {v['thesis']:.4f} | {v['difference_pct']:+.1f} % |" for k, v in cmp.items()],
        "",
        f"Table 5.1 as printed misses (5.34) by {rec[0]['rms_misfit_pct']:.1f} % RMS. Changed alone, "
        f"{best['field']} = {best['value']:.4g} (Table 5.1: {best['table_5_1']:.4g}) reproduces all six "
        f"numbers within {best['rms_misfit_pct']:.2f} %; next, {rec[2]['field']} = {rec[2]['value']:.4g} "
        f"({rec[2]['rms_misfit_pct']:.2f} %).", "",
        "## Regular form (5.14)–(5.15), as (5.37)", "", "Ā:", "", *_matrix(d["regular_form"]["A_bar"]), "",
        f"B̄ = [0, 0, 0, {d['regular_form']['B_bar'][3]:.4f}]ᵀ ((5.37): −400.4251); "
        f"(n1+n2)/(n2+n4) = {d['regular_form']['c']:.4f} (0.7686); n3/(n2+n4) = "
        f"{d['regular_form']['n3_over_n2_plus_n4']:.4f} (31.4484).", "",
        "## Sliding surface (5.18)", "",
        f"Reduced-order poles {', '.join(d['poles'])} → σ = {g['delta1']:.4g}·ω1 + {g['delta2']:.4g}·ω2 + "
        f"{g['delta3']:.4g}·ω3 + ω4 ((5.36): 6.9, 2.2, 13.7).", "",
        "## Law (5.29) in the form (5.41)", "",
        "| coefficient | here | (5.41) |", "|---|---:|---:|",
        *[f"| {k} | {v['here']:.5g} | {v['thesis']:.5g} |" for k, v in law.items()], "",
        "u = scale·{omega2·ω2 + omega3·ω3 + omega4·ω4 + [beta_gain·β + gamma_gain·γ + ρ]·σ/|σ|}, "
        "β and γ the bounds (5.35).", "",
        "## LQR on the same model", "",
        f"K = [{', '.join(f'{k:.4g}' for k in d['lqr']['K'])}] (u = −K·x); closed-loop poles "
        f"{', '.join(d['lqr']['poles'])}; weights: {d['lqr']['weights']}.", "",
        "## Simulated from 0.4363 rad", "",
        "| controller | fell | max pitch from 3 s [rad] | pitch at the end [rad] | time saturated |",
        "|---|---|---:|---:|---:|",
        *[f"| {k} | {v['fell']} | "
          f"{'fell before 3 s' if v['max_pitch_after_3s'] is None else format(v['max_pitch_after_3s'], '.4f')} | "
          f"{v['pitch_at_end']:.4f} | {v['saturated_fraction'] * 100:.1f} % |" for k, v in sims.items()], "",
        "The simulation feeds the controller the true state; the firmware feeds it the attitude "
        "filter's pitch, the gyro's rate and the wheels' rate from the encoders over 20 ms (one "
        "count is 0.16 rad/s): fast poles whose gains amplify that noise can settle here and "
        "fall on the robot. `--upload` measures it.", "",
        "![pitch](pitch.png)", ""], warnings, failure))
    files = {"design.json": json.dumps(_public(d), indent=1, default=json_default).encode(),
             "report.md": md.encode(), "pitch.png": png,
             "report.html": _html(md, {"pitch.png": png}).encode()}
    if not failure:
        files["gains.json"] = json.dumps(g, indent=1).encode()
    _publish(args.out, files)
    if failure:
        raise UserError(f"{failure}; no gains.json written (the report is in {args.out})")
    smc = sims["smc"]
    peak = smc["max_pitch_after_3s"]
    after = f" (max pitch from 3 s {peak:.4f} rad)" if peak is not None else " before 3 s"
    print(f"twip SMC: δ = {g['delta1']:.4g}, {g['delta2']:.4g}, {g['delta3']:.4g}, ρ = {g['rho']:g}; "
          f"simulated from 0.4363 rad: {'fell' if smc['fell'] else 'balanced'}{after}; "
          f"{args.out / 'gains.json'}")
    return _upload(args, args.out, g) if args.upload else 0




