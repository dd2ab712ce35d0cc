"""``twr identify motor`` and ``twr identify run``."""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

from link.errors import UserError
from link.files import atomic_write, check_output_dir, new_dir, publish_dir

from . import analysis, data, protocol, report
from .datasheet import load as load_datasheet


def register(sub) -> None:
    p = sub.add_parser("identify", help="DC motor identification: K_T, K_E, B_M, J_M and a report")
    s = p.add_subparsers(dest="identify_command", metavar="COMMAND", required=True)

    m = s.add_parser("motor", help="identify a motor from a rig recording",
                     description="Fit friction (steady segments) and inertia (acceleration stages) "
                                 "to an MCAP log with motor_sample or a CSV t,duty,current,count[,voltage]; "
                                 "writes DIR/params.json, DIR/report.md and DIR/report.html.")
    m.add_argument("input", type=Path,
                   help="MCAP log with motor_sample, or CSV t,duty,current,count[,voltage] (s, -1..1, A, counts, V)")
    m.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="report folder (params.json, report.md, report.html); replaced as a whole")
    m.add_argument("--datasheet", type=Path, metavar="FILE", help="TOML or JSON with Table B.1's fields")
    m.add_argument("--cpr", type=positive_int, default=1920,
                   help="encoder counts per output revolution (default 1920)")
    m.add_argument("--reverse-encoder", action="store_true",
                   help="the encoder counts down when the motor turns forward (A/B swapped)")
    m.set_defaults(func=cmd_motor)

    r = s.add_parser("run", help="drive a motor rig through the experiment, log it, identify",
                     description="Drive a motor rig (set_duty) through the thesis protocol or a quick "
                                 "one, log it to DIR/run.mcap, then identify and write the report.")
    r.add_argument("port", help="port string of a motor rig, e.g. sim:motor-rig?fast=1")
    r.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="report folder (run.mcap, params.json, report.html); replaced as a whole")
    r.add_argument("--protocol", choices=("thesis", "quick"), default="thesis",
                   help="thesis: the duty steps of Appendix C (181 s); quick: a shortened set "
                        "(49 s) for a first look (default thesis)")
    r.add_argument("--baud", type=positive_int, default=115200,
                   help="serial baud rate [bit/s] (default 115200)")
    r.add_argument("--datasheet", type=Path, metavar="FILE",
                   help="TOML or JSON with Table B.1's fields (default: the thesis's motor)")
    r.add_argument("--cpr", type=positive_int, default=1920,
                   help="encoder counts per output revolution (default 1920)")
    r.add_argument("--reverse-encoder", action="store_true",
                   help="the encoder counts down when the motor turns forward (A/B swapped)")
    r.set_defaults(func=cmd_run)


def positive_int(text: str) -> int:
    import argparse

    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{v} must be positive")
    return v


def _say(msg: str) -> None:
    """One line per stage on stderr, at a terminal or in a pipe (results go to stdout)."""
    print(f"twr identify: {msg}", file=sys.stderr, flush=True)


def _check_out(out: Path) -> None:
    check_output_dir(out)
    if out.is_dir() and any(out.iterdir()) and not (out / "params.json").exists():
        raise UserError(f"--out {out} holds files that are not a twr report; the report folder is "
                        "replaced as a whole, so give a new or a report folder")


def identify_to(out: Path, rec: data.Recording, sheet, work: Path | None = None) -> analysis.Identification:
    """Identify ``rec`` and publish the report as the folder ``out``, replacing an old one
    as a whole; ``work`` is a folder from :func:`new_dir` that already holds files of the
    run (its log), else a new one is made."""
    res = analysis.identify(rec, sheet, progress=_say)
    tmp = work or new_dir(out)
    try:
        _say("writing the report")
        report.write(tmp, rec, res, sheet)
        publish_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return res


def print_table(res: analysis.Identification, file=None) -> None:
    file = file or sys.stdout
    print(f"{'param':6s}{'value':>12s}{'std':>11s}  {'unit':12s} method", file=file)
    for k, v in res.params.items():
        std = "–" if v["std"] is None else f"{v['std']:.3g}"
        print(f"{k:6s}{v['value']:12.5g}{std:>11s}  {v['unit']:12s} {v['method']}", file=file)


def cmd_motor(args) -> int:
    _check_out(args.out)
    sheet = load_datasheet(args.datasheet)
    rec = data.read(args.input, args.cpr, args.reverse_encoder)
    data.check_current_scale(rec, sheet.stall_current_a, args.input)
    res = identify_to(args.out, rec, sheet)
    print_table(res)
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"report: {args.out / 'report.html'}")
    return 0


def cmd_run(args) -> int:
    import json

    import numpy as np

    from link.mcaplog import McapLog
    from link.session import Session

    _check_out(args.out)
    sheet = load_datasheet(args.datasheet)
    plan = protocol.schedule(args.protocol)
    total = protocol.duration(args.protocol)
    work = new_dir(args.out)  # the log, then the report, published together as DIR
    try:
        with Session(args.port, baud=args.baud) as s:
            hello = s.open()
            if hello["robot"] != "motor-rig":
                raise UserError(f"{args.port} is a {hello['robot']}, not a motor rig; identification "
                                "drives the motor freely and must run on the bench (Figure C.8)")
            log = McapLog(work / "run.mcap", hello["robot"], {"port": args.port, "protocol": args.protocol,
                                                               **{k: str(v) for k, v in hello.items()}})
            rows = []
            try:
                step, t_next, t_dev = 0, None, None
                last_report = time.monotonic()
                while step <= len(plan):
                    chunk = s.poll(0.05)
                    if s.ended:
                        raise UserError(f"{args.port}: {s.ended}")
                    if chunk is None:
                        continue
                    log.chunk(chunk, s.clock.to_host_ns)
                    for m, dev in zip(chunk.messages, chunk.device_us):
                        if m.name == "motor_sample":
                            f = m.fields
                            t_dev = dev / 1e6
                            rows.append((t_dev, f["duty"], f["current"], f["count"], f["supply_v"]))
                    log.tick(chunk.host_ns)
                    if t_dev is None:
                        continue
                    if t_next is None or t_dev >= t_next:
                        if step == len(plan):
                            break
                        duty, hold = plan[step]
                        s.command("set_duty", {"duty_left": duty, "duty_right": 0.0})
                        t_next = (t_dev if t_next is None else t_next) + hold
                        step += 1
                    if time.monotonic() - last_report > 1.0:
                        last_report = time.monotonic()
                        _say(f"{args.protocol} protocol: step {step}/{len(plan)}, "
                             f"{100 * min(1.0, (t_dev - rows[0][0]) / total):.0f} %")
                s.command("set_duty", {"duty_left": 0.0, "duty_right": 0.0})
            finally:
                log.close()
        a = np.array(rows, float)
        if len(a) < 50:
            raise UserError(f"{args.port}: only {len(a)} motor samples arrived; is the rig streaming?")
        rec = data.Recording(a[:, 0] - a[0, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 1] * a[:, 4], args.cpr,
                             {"port": args.port, "protocol": args.protocol})
        if args.reverse_encoder:
            rec = data.reverse_encoder(rec)
        data.check(rec, args.port)
        data.check_current_scale(rec, sheet.stall_current_a, args.port)
        atomic_write(work / "run.json", json.dumps({"port": args.port, "protocol": args.protocol,
                                                     "hello": hello, "samples": len(a)}, indent=1).encode())
        res = identify_to(args.out, rec, sheet, work)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    print_table(res)
    print(f"log: {args.out / 'run.mcap'}; report: {args.out / 'report.html'}")
    return 0
