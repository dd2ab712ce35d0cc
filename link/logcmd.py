"""``twr log``, ``twr recover`` and ``twr export``."""

from __future__ import annotations

import csv
import io
import json
import math
import signal
import socket
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.live import Live
from rich.table import Table

from .catalog import CATALOG
from .commands import message_table
from .errors import UserError
from .files import atomic_write, check_output_dir, check_output_file
from .mcaplog import RAW_ENCODING, McapLog, check_mcap, read_records, recover, toolkit_version
from .session import Session

LIVE_REFRESH_HZ = 4
STATS_PERIOD_S = 1.0


def register(sub) -> None:
    p = sub.add_parser(
        "log", help="log a live device to MCAP (survives disconnects, Ctrl-C and crashes)",
        description="Connect to PORT (serial device, socket://, can:<iface>:<chan> or sim:<device>), "
                    "identify the robot, and log every message, the raw bytes and the link "
                    "statistics to an MCAP file until --duration, Ctrl-C or SIGTERM.")
    p.add_argument("port", help="port string: /dev/ttyUSB0, COM7, /dev/rfcomm0, socket://host:port, "
                                "can:slcan:/dev/ttyACM0, sim:twip?seed=3 …")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.mcap", help="log file to write")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--baud", type=int, default=115200, help="serial baud rate (default 115200)")
    p.add_argument("--dialect", choices=("auto", "binary", "text"), default="auto",
                   help="wire dialect (default: detect)")
    p.add_argument("--no-reconnect", action="store_true",
                   help="end the log when the device goes away instead of waiting for it")
    p.add_argument("--quiet", action="store_true", help="no live table and no summary table")
    p.add_argument("--json", action="store_true",
                   help="print the final summary as one JSON object on stdout")
    p.add_argument("--force", action="store_true", help="replace FILE.mcap if it exists")
    p.set_defaults(func=cmd_log)

    p = sub.add_parser("recover", help="rescue what is readable of a log cut short (SIGKILL, power loss)",
                       description="Rewrite every readable record of a damaged or unfinished MCAP "
                                   "log into a valid, finished file.")
    p.add_argument("broken", type=Path, help="the damaged .mcap")
    p.add_argument("--out", type=Path, required=True, metavar="FIXED.mcap",
                   help="where to write the finished log (a new file)")
    p.add_argument("--force", action="store_true", help="replace FIXED.mcap if it exists")
    p.set_defaults(func=cmd_recover)

    p = sub.add_parser("export", help="export an MCAP log to one CSV per channel",
                       description="Write DIR/<channel>.csv for each channel of a twr log: host and "
                                   "device time in seconds, seq, then the message fields (SI units).")
    p.add_argument("log", type=Path, help="an .mcap written by `twr log`")
    p.add_argument("--csv", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="only these channels (full topic like /twip/imu_raw, or the message name)")
    p.set_defaults(func=cmd_export)


# ---------------------------------------------------------------- twr log

class _Stop:
    def __init__(self) -> None:
        self.reason: str | None = None

    def __call__(self, signum, frame) -> None:
        self.reason = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"


def cmd_log(args) -> int:
    check_output_file(args.out, overwrite=args.force)
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise UserError(f"--duration {args.duration:g}: give a positive number of seconds")
    summary = log_session(args)
    if args.json:
        print(json.dumps(summary))
    elif not args.quiet:
        Console().print(_summary_table(summary))
    return 0


def log_session(args) -> dict:
    """Log ``args.port`` to ``args.out`` until the duration, a signal, or the device leaves;
    returns the summary.  The file is finished on every exit path."""
    stop = _Stop()
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _log(args, stop)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _log(args, stop: _Stop) -> dict:
    session = Session(args.port, baud=args.baud, dialect=args.dialect,
                      reconnect=not args.no_reconnect)
    hello = session.open()
    meta = {"port": args.port, "baud": args.baud, "dialect_requested": args.dialect,
            "robot": hello["robot"], "board": hello["board"], "firmware": hello["firmware"],
            "protocol": hello["protocol"], "serial": hello["serial"],
            "toolkit": f"twr-toolkit {toolkit_version()}", "host": socket.gethostname(),
            "started_ns": time.time_ns()}
    log = McapLog(args.out, hello["robot"], meta)
    console = Console(stderr=True)
    live = Live(console=console, refresh_per_second=LIVE_REFRESH_HZ, transient=False) \
        if console.is_terminal and not args.quiet else None
    t0 = time.monotonic()
    start_ns = time.time_ns()
    next_stats = t0 + STATS_PERIOD_S
    prev_counts: dict[str, int] = {}
    rates: dict[str, float] = {}
    reason = None
    try:
        if live:
            live.start()
        while True:
            if stop.reason:
                reason = stop.reason
                break
            if args.duration is not None and time.monotonic() - t0 >= args.duration:
                reason = f"duration reached ({args.duration:g} s)"
                break
            if session.ended:
                reason = session.ended
                break
            chunk = session.poll(0.05)
            if chunk is not None:
                log.chunk(chunk, session.clock.to_host_ns)
            now = time.monotonic()
            if now >= next_stats:
                counts = session.decoder.stats["by_message"]
                span = now - next_stats + STATS_PERIOD_S
                rates = {k: (v - prev_counts.get(k, 0)) / span for k, v in counts.items()}
                prev_counts = dict(counts)
                next_stats = now + STATS_PERIOD_S
                log.stats(_stats_record(session, rates), time.time_ns())
                if live:
                    live.update(_live_table(session, rates, args.out, now - t0))
            log.tick(time.time_ns())
    finally:
        if live:
            live.stop()
        try:
            log.stats(_stats_record(session, rates), time.time_ns())
        finally:
            log.close()
            session.close()
    print(f"twr log: stopped: {reason}; {log.messages} messages in {args.out}", file=sys.stderr)
    return _summary(session, args, start_ns, reason, log.messages)


def _stats_record(session: Session, rates: dict) -> dict:
    s = session.stats()
    s["rates_hz"] = {k: round(v, 3) for k, v in rates.items()}
    return s


def _summary(session: Session, args, start_ns: int, reason: str, logged: int) -> dict:
    s = session.stats()
    end_ns = time.time_ns()
    span = max((end_ns - start_ns) / 1e9, 1e-9)
    s.update({
        "out": str(args.out), "port": args.port, "robot": session.hello["robot"],
        "stopped": reason, "duration_s": round(span, 3), "messages_logged": logged,
        "rates_hz": {k: round(v / span, 3) for k, v in s["by_message"].items()},
        "gaps": [{"start_s": round((g.start_ns - start_ns) / 1e9, 3),
                  "end_s": None if g.end_ns is None else round((g.end_ns - start_ns) / 1e9, 3),
                  "reason": g.reason} for g in session.gaps],
    })
    s["reconnects"] = session.reconnects
    return s


def _live_table(session: Session, rates: dict, out: Path, elapsed: float) -> Table:
    s = session.stats()
    up = session.transport is not None
    t = message_table(f"twr log → {out}   {elapsed:6.1f} s   {session.hello['robot']} on "
                      f"{session.port}   {s['link_state'].upper() if not up else 'connected'}",
                      s, {"rate [Hz]": lambda name: f"{rates.get(name, 0) if up else 0:.1f}"})
    rtt = "-" if s["rtt_ms"] is None else f"{s['rtt_ms']:.1f} ms"
    age = "-" if s["age_s"] is None else f"{s['age_s']:.2f} s"
    t.caption = (f"device {s['device_state'] or '?'}  crc {s['crc_errors']}  framing "
                 f"{s['framing_errors']}  lost {s['lost']}  reconnects {s['reconnects']}  "
                 f"rtt {rtt}  last frame {age} ago")
    if s["device_state"] == "fallen":
        t.caption += "\nthe pendulum has fallen: stand it up and send set_mode run"
    return t


def _summary_table(s: dict) -> Table:
    t = message_table(f"{s['out']}: {s['messages_logged']} messages, {s['duration_s']:.1f} s ({s['stopped']})",
                      s, {"mean rate [Hz]": lambda name: f"{s['rates_hz'][name]:.2f}"})
    t.caption = (f"crc_errors {s['crc_errors']}  framing_errors {s['framing_errors']}  lost {s['lost']}  "
                 f"reconnects {s['reconnects']}  gaps {len(s['gaps'])}")
    return t


# ---------------------------------------------------------------- recover, export

def cmd_recover(args) -> int:
    check_mcap(args.broken)
    if args.out.resolve() == args.broken.resolve():
        raise UserError("--out must differ from the damaged file; it is kept as it is")
    check_output_file(args.out, overwrite=args.force)
    result = recover(args.broken, args.out)
    n = sum(result["messages"].values())
    if n == 0:
        args.out.unlink(missing_ok=True)
        raise UserError(f"{args.broken}: no readable message; nothing to recover")
    print(f"twr recover: {n} messages on {len(result['messages'])} channels written to {args.out}")
    return 0


def cmd_export(args) -> int:
    check_mcap(args.log)
    check_output_dir(args.csv, "--csv")
    wanted = set(args.topics or ())
    seen: set[str] = set()
    rows: dict[str, list] = {}
    headers: dict[str, list[str]] = {}
    for item in read_records(args.log):
        if not isinstance(item, tuple):
            continue
        _, ch, msg = item
        name = ch.topic.rsplit("/", 1)[-1]
        seen.add(ch.topic)
        if wanted and ch.topic not in wanted and name not in wanted:
            continue
        if ch.message_encoding == RAW_ENCODING:
            continue  # raw bytes: `twr decode` reads them, a CSV cannot
        doc = json.loads(msg.data)
        if ch.topic not in headers:
            fields = list(CATALOG[name].field_names) if name in CATALOG else \
                [k for k, v in doc.items() if not isinstance(v, (dict, list))]
            headers[ch.topic] = fields
            rows[ch.topic] = []
        dev = doc.get("t_us")
        rows[ch.topic].append([f"{msg.log_time / 1e9:.9f}",
                               "" if dev is None else f"{dev / 1e6:.6f}",
                               f"{msg.publish_time / 1e9:.9f}", doc.get("seq", msg.sequence),
                               *(doc.get(f) for f in headers[ch.topic])])
    unknown = sorted(w for w in wanted if not any(t == w or t.rsplit("/", 1)[-1] == w for t in seen))
    if unknown:
        raise UserError(f"{args.log}: no channel {', '.join(unknown)}; the log has "
                        f"{', '.join(sorted(seen)) or 'no channel'}")
    if not rows:
        raise UserError(f"{args.log}: no message on {'those topics' if wanted else 'any channel'}"
                        f"{' (' + ', '.join(sorted(wanted)) + ')' if wanted else ''}")
    try:
        args.csv.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"cannot create {args.csv}: {e.strerror}; choose a writable --csv DIR") from None
    for topic, body in rows.items():
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["host_time_s", "device_time_s", "publish_time_s", "seq", *headers[topic]])
        w.writerows(body)
        atomic_write(args.csv / f"{topic.strip('/').replace('/', '_')}.csv", buf.getvalue().encode())
    print(f"twr export: {sum(len(b) for b in rows.values())} rows in {len(rows)} files under {args.csv}")
    return 0
