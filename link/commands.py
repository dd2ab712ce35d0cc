"""``twr decode`` and ``twr demo``."""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from .catalog import CATALOG
from .errors import UserError
from .decoder import Decoder
from .files import atomic_write, check_output_dir, check_output_file
from .frame import encode

CHUNK = 1 << 16


def register(sub) -> None:
    p = sub.add_parser(
        "decode", help="decode a raw capture file and count its messages and errors",
        description="Decode a file of raw bytes captured from a robot's port (either dialect) and "
                    "print the count of every message and every error counter.")
    p.add_argument("capture", type=Path, help="file of raw bytes as read from the serial port")
    p.add_argument("--dialect", choices=("auto", "binary", "text"), default="auto",
                   help="wire dialect; 'auto' locks onto the first valid frame or line (default)")
    p.add_argument("--json", action="store_true",
                   help="print the counters as one JSON object instead of a table")
    p.add_argument("--csv", type=Path, metavar="DIR",
                   help="also write DIR/<message>.csv per message: seq, t_us [us], then the "
                        "catalog fields in SI units")
    p.set_defaults(func=cmd_decode)

    p = sub.add_parser("demo", help="run the toolkit end to end on built-in virtual devices",
                       description="Encode a burst of every catalog message in both dialects, "
                                   "mix in line noise, decode it back and print what came back.")
    p.add_argument("--rounds", type=int, default=20, help="messages of each kind to send (default 20)")
    p.add_argument("--out", type=Path, default=Path("twr-demo.mcap"), metavar="FILE.mcap",
                   help="where the demo writes its 10 s log of a virtual twip (default ./twr-demo.mcap)")
    p.add_argument("--log-seconds", type=float, default=10.0, metavar="S",
                   help="how long to log the virtual twip (default 10)")
    p.set_defaults(func=cmd_demo)


def read_capture(path: Path) -> bytes:
    if not path.exists():
        raise UserError(f"{path}: no such file; pass the path of a raw capture "
                        "(for example one written by `twr sim --capture`)")
    if path.is_dir():
        raise UserError(f"{path} is a directory; pass a capture file")
    data = path.read_bytes()
    from .mcaplog import MAGIC

    if data.startswith(MAGIC):
        raise UserError(f"{path} is an MCAP log, not a raw capture; read it with "
                        f"`twr export {path} --csv DIR` (its /<robot>/raw channel holds the bytes)")
    if not data:
        raise UserError(f"{path} is empty; nothing was captured, check the port and capture again")
    return data


def cmd_decode(args) -> int:
    if args.csv is not None:
        check_output_dir(args.csv, "--csv")
    data = read_capture(args.capture)
    dec = Decoder(args.dialect)
    rows: dict[str, list] = {}
    keep = args.csv is not None
    for i in range(0, len(data), CHUNK):
        msgs = dec.feed(data[i:i + CHUNK])
        if keep:
            for m in msgs:
                rows.setdefault(m.name, []).append(m)
    stats = dec.stats
    if stats["frames"] == 0:
        errors = ", ".join(f"{k} {stats[k]}" for k in ("crc_errors", "framing_errors", "oversize",
                                                         "unknown_ids") if stats[k])
        raise UserError(f"{args.capture}: no valid {args.dialect if args.dialect != 'auto' else ''}"
                        f"{' ' if args.dialect != 'auto' else ''}frame in {len(data)} bytes"
                        f"{' (' + errors + ')' if errors else ''}; is it a twr capture "
                        "(truncated or in the other dialect)? try --dialect binary or text")
    if dec.pending:
        print(f"twr decode: warning: the last {dec.pending} bytes are an incomplete frame "
              "(capture cut off mid-frame); they were not decoded", file=sys.stderr)
    if keep:
        write_csvs(args.csv, rows)
    if args.json:
        print(json.dumps(stats, sort_keys=False))
    else:
        print_stats(stats, title=str(args.capture))
    return 0


def write_csvs(directory: Path, rows: dict[str, list]) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create {directory}: {exc.strerror}; choose a writable --csv DIR")
    for name, msgs in rows.items():
        fields = CATALOG[name].field_names
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(("seq", "t_us", *fields))
        for m in msgs:
            w.writerow((m.seq, m.t_us, *(m.fields[f] for f in fields)))
        atomic_write(directory / f"{name}.csv", buf.getvalue().encode())


def message_table(title: str, stats: dict, columns: dict | None = None) -> Table:
    """One row per message seen, in catalog order (rows never move): name, the ``columns``
    (header -> f(name) -> text), frames and frames lost, from counters with the
    ``twr decode --json`` keys."""
    columns = columns or {}
    t = Table(title=title)
    t.add_column("message")
    for header in (*columns, "frames", "lost"):
        t.add_column(header, justify="right")
    order = sorted(stats["by_message"].items(),
                   key=lambda kv: (CATALOG[kv[0]].msg_id if kv[0] in CATALOG else 256, kv[0]))
    for name, n in order:
        t.add_row(name, *(f(name) for f in columns.values()), str(n),
                  str(stats["lost_by_message"].get(name, 0)))
    return t


def print_stats(stats: dict, title: str, console: Console | None = None) -> None:
    console = console or Console()
    console.print(message_table(f"{title} — {stats['dialect']} dialect", stats,
                                {"id": lambda name: f"0x{CATALOG[name].msg_id:02x}"}))
    console.print(
        "frames {frames}   crc_errors {crc_errors}   framing_errors {framing_errors}   "
        "oversize {oversize}   unknown_ids {unknown_ids}   lost {lost}   duplicates {duplicates}   "
        "reorders {reorders}".format(**stats), highlight=False)


def example_fields(name: str, i: int = 0) -> dict:
    """Plausible values for every field of a message (used by the demo and tests)."""
    out = {}
    for k, f in enumerate(CATALOG[name].fields):
        if f.wire == "enum":
            out[f.name] = f.labels[(i + k) % len(f.labels)]
        elif f.wire.startswith("str"):
            out[f.name] = f"v0.{i % 100}"[: f.str_len]
        elif f.is_float:
            out[f.name] = round(0.125 * ((i * 7 + k * 3) % 17 - 8), 6)
        elif f.wire.startswith("u"):
            out[f.name] = (i * 31 + k) % 250
        else:
            out[f.name] = (i * 31 + k) % 250 - 125
    return out


def cmd_demo(args) -> int:
    import random

    check_output_file(args.out)  # the demo's own log and report: replaced on every run
    check_output_dir(_demo_report(args.out))
    rng = random.Random(7)
    console = Console()
    ok = True
    for dialect in ("binary", "text"):
        sent, stream = [], bytearray()
        for i in range(args.rounds):
            for name in CATALOG:
                fields = example_fields(name, i)
                sent.append((name, fields))
                stream += encode(name, fields, seq=i, t_us=1000 * i, dialect=dialect)
                if rng.random() < 0.05:  # a burst of line noise between frames
                    stream += bytes(rng.randrange(1, 256) for _ in range(rng.randrange(1, 8)))
                    stream += b"\x00" if dialect == "binary" else b"\r\n"
        dec = Decoder()
        got = []
        for j in range(0, len(stream), 64):
            got += dec.feed(bytes(stream[j:j + 64]))
        back = [(m.name, m.fields) for m in got]
        same = back == sent
        ok &= same
        print_stats(dec.stats, title=f"demo burst, {len(stream)} bytes in 64-byte chunks", console=console)
        console.print(f"{dialect}: {len(back)}/{len(sent)} messages back, "
                      f"{'identical to what was sent' if same else 'MISMATCH'}\n", highlight=False)
    ok &= _demo_virtual_devices(console)
    ok &= _demo_calibration(console)
    ok &= _demo_identification(console, _demo_report(args.out))
    ok &= _demo_log(console, args.out, args.log_seconds)
    return 0 if ok else 1


def _demo_report(out: Path) -> Path:
    return out.with_name(out.stem + "-motor")


def _demo_identification(console: Console, out: Path) -> bool:
    """`twr identify run sim:motor-rig?fast=1 --protocol quick`: drive, log, fit, report."""
    import argparse

    from identify.cli import cmd_run

    console.print(f"identifying the virtual motor rig (quick protocol) into {out}/ …", highlight=False)
    cmd_run(argparse.Namespace(port="sim:motor-rig?fast=1&seed=1", out=out, protocol="quick",
                               baud=115200, datasheet=None, cpr=1920, reverse_encoder=False))
    params = json.loads((out / "params.json").read_text())
    ok = abs(params["J_M"]["value"] / 1.032e-3 - 1) < 0.03 and abs(params["B_M"]["value"] / 5.85e-4 - 1) < 0.15
    console.print(f"the rig's true J_M 1.032e-3 kg·m², B_M 5.85e-4 N·m·s/rad: "
                  f"{'recovered' if ok else 'MISMATCH'}\n", highlight=False)
    return ok


def _demo_calibration(console: Console) -> bool:
    """Calibrate the virtual pendulum's IMU from a hand-turned session; error before/after."""
    import numpy as np

    from calibrate import multipos
    from calibrate.mpu9250 import G, accel_si_per_count, gyro_si_per_count
    from sim_devices.ports import make_link

    lk = make_link("twip", {"seed": "7"})
    lk.device.receive(encode("set_mode", {"mode": "calibrate"}))
    dec, rows = Decoder(), []
    while not lk.device.programme.done(lk.device.t):
        lk.run(0.5, bounded=False)
        rows += [(m.t_us / 1e6, *(m.fields[k] for k in ("ax", "ay", "az", "gx", "gy", "gz")))
                 for m in dec.feed(lk.take()) if m.name == "imu_raw"]
    a = np.array(rows, float)
    true = lk.device.imu_model
    ka, kg = accel_si_per_count(true.accel_fs_g), gyro_si_per_count(true.gyro_fs_dps)
    cal = multipos.calibrate(a[:, 0], a[:, 1:4] * ka, a[:, 4:7] * kg)
    rng = np.random.default_rng(0)  # new poses: what the calibrated sensor reads
    u = rng.normal(size=(1000, 3))
    f = G * u / np.linalg.norm(u, axis=1, keepdims=True)
    raw = (f @ np.linalg.inv(true.accel.TK).T + np.array(true.accel.bias)) * ka
    before = np.abs(np.linalg.norm(raw, axis=1) - G).max()
    after = np.abs(np.linalg.norm(cal.accel.apply(raw), axis=1) - G).max()
    gscale = np.abs(np.array(cal.gyro.scale) * kg / np.array(true.gyro.scale) - 1).max()
    q = cal.quality
    console.print(f"IMU calibration of the virtual twip ({len(q['static_intervals'])} hand-turned "
                  f"poses): |a| error on 1000 new poses {before:.3f} -> {after:.4f} m/s²; gravity "
                  f"carried through the motions {q['gravity_direction_rms_before_deg']:.2f}° -> "
                  f"{q['gravity_direction_rms_after_deg']:.3f}°; gyro scale error {gscale * 100:.3f} %\n",
                  highlight=False)
    return after < 0.01


def _demo_log(console: Console, out: Path, seconds: float) -> bool:
    """Log an in-process twip through the live link, as `twr log sim:twip` does."""
    import argparse

    from .logcmd import log_session
    from .mcaplog import read_records

    console.print(f"logging a virtual twip for {seconds:g} s to {out} …", highlight=False)
    summary = log_session(argparse.Namespace(
        port="sim:twip?seed=1", out=out, duration=seconds, baud=115200, dialect="auto",
        no_reconnect=True, quiet=True, json=False))
    topics: dict[str, int] = {}
    for item in read_records(out):
        if isinstance(item, tuple):
            topics[item[1].topic] = topics.get(item[1].topic, 0) + 1
    json_msgs = sum(n for t, n in topics.items() if t.startswith("/twip/") and t != "/twip/raw")
    same = json_msgs == summary["frames"] and summary["lost"] == summary["crc_errors"] == 0
    console.print(f"log: {out.resolve()} — {json_msgs} messages on {len(topics)} channels, "
                  f"{'every frame received is in it' if same else 'MISMATCH'}; open it in Foxglove "
                  f"or run `twr export {out} --csv DIR`", highlight=False)
    return same


def _demo_virtual_devices(console: Console) -> bool:
    """Each virtual device for 10 s of device time, decoded and checked against its ground truth."""
    from sim_devices.ports import make_link

    ok = True
    for kind in ("twip", "twmr", "motor-rig"):
        link = make_link(kind, {"seed": "1", "drop": "0.001"})
        dec = Decoder()
        for _ in range(200):
            link.run(0.05, bounded=False)
            dec.feed(link.take())
        truth = link.truth()
        expected = {k: v for k, v in truth["frames_intact"].items() if v}
        same = dec.stats["by_message"] == expected
        ok &= same
        print_stats(dec.stats, title=f"virtual {kind}, 10 s, 0.1 % of bytes dropped", console=console)
        damaged = sum(truth["faults"]["corrupted"].values())
        console.print(f"{kind}: {dec.stats['frames']} frames decoded, {damaged} damaged by the "
                      f"injected faults; {'matches the ground truth' if same else 'MISMATCH'}\n",
                      highlight=False)
    return ok
