"""Soak: an hour of device time of a virtual twip at 1 kHz imu_raw through `twr log`.

    python benchmarks/soak.py [--device-s 3600] [--speed 10]

The device (`twr sim twip --tcp`) runs `--speed` times faster than the wall clock with
byte drops, bit flips, burst losses, three disconnects (at ¼, ½ and ¾ of the run) and a
firmware reset (at 0.55); `twr log` logs it with reconnects.  At the end:

* every frame the capture's ground truth says reached the logger intact (the bytes of the
  `delivered` ranges, decoded by a reference receiver) is in the MCAP file exactly once;
* every disconnect is a recorded gap, and the reset is counted;
* the file opens in the Python mcap reader (and in @mcap/core when tests/mcap_ts has it);
* the logger's resident memory at 5, 30 and 60 minutes of device time stays flat.

Prints a table and one JSON object; exit status 1 when a check fails.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
IMU_HZ = 1000
WIRE_BAUD = 20_000_000  # the virtual wire is no bottleneck: the logger is what is measured


def _twr(*args: str) -> list[str]:
    return [sys.executable, "-m", "twr", *args]


def _rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def _expected(cap: bytes, delivered: list) -> Counter:
    """What a correct receiver decodes from the bytes that reached it (a delimiter at each
    break, as the session's decoder gets on a disconnect)."""
    from twr.link import Decoder

    dec = Decoder("binary")
    out: Counter = Counter()
    for start, end in delivered:
        for m in dec.feed(cap[start:end] + b"\x00"):
            out[(m.name, m.seq, json.dumps(m.fields, sort_keys=True))] += 1
    return out


def _logged(path: Path) -> tuple[Counter, int]:
    from mcap.reader import make_reader

    out: Counter = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "the log is not finished"
        for _, ch, msg in reader.iter_messages():
            name = ch.topic.rsplit("/", 1)[-1]
            if ch.message_encoding != "json" or ch.topic.startswith("/link/"):
                continue
            d = json.loads(msg.data)
            fields = {k: v for k, v in d.items() if k not in ("seq", "t_us")}
            out[(name, d["seq"], json.dumps(fields, sort_keys=True))] += 1
    return out, summary.statistics.message_count


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device-s", type=float, default=3600.0, help="device time to run [s] (default 3600)")
    ap.add_argument("--speed", type=float, default=10.0, help="device seconds per wall second (default 10)")
    ap.add_argument("--keep", type=Path, help="keep the capture and the log in this folder")
    args = ap.parse_args()
    d = args.device_s
    work = Path(tempfile.mkdtemp(prefix="twr-soak-"))
    cap, log = work / "cap.bin", work / "soak.mcap"
    drops = ",".join(f"{d * f:g}" for f in (0.25, 0.5, 0.75))
    sim = subprocess.Popen(_twr("sim", "twip", "--tcp", "127.0.0.1:0", "--baud", str(WIRE_BAUD),
                                "--speed", f"{args.speed:g}", "--duration", f"{d:g}", "--seed", "7",
                                "--capture", str(cap), "--drop-bytes", "2e-5", "--flip-bits", "2e-6",
                                "--burst-loss", "1e-4", "--disconnect-at", drops,
                                "--reset-at", f"{0.55 * d:g}", "--stream-rate", f"imu_raw={IMU_HZ}"),
                           cwd=HERE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port = sim.stdout.readline().split(" ", 1)[1].strip()
    t0 = time.monotonic()
    logger = subprocess.Popen(_twr("log", port, "--out", str(log), "--quiet", "--json"), cwd=HERE,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rss: list[tuple[float, int]] = []  # (device s, kB)
    done = threading.Event()

    def sample() -> None:
        while not done.is_set():
            kb = _rss_kb(logger.pid)
            if kb is not None:
                rss.append(((time.monotonic() - t0) * args.speed, kb))
            done.wait(1.0)

    threading.Thread(target=sample, daemon=True).start()
    sim_err = sim.communicate(timeout=d / args.speed * 3 + 120)[1]
    time.sleep(2.0)  # the logger takes the last bytes, then sees the device gone
    logger.send_signal(signal.SIGTERM)
    out, err = logger.communicate(timeout=30)
    wall = time.monotonic() - t0
    done.set()
    summary = json.loads(out)
    truth = json.loads(Path(str(cap) + ".json").read_text())

    expected = _expected(cap.read_bytes(), truth["delivered"])
    got, records = _logged(log)
    missing = expected - got
    extra = got - expected
    twice = sum(1 for k, n in got.items() if n > 1 and expected.get(k, 0) < n)

    def peak(minutes: float) -> int | None:
        window = [kb for t, kb in rss if t <= minutes * 60]
        return max(window) if window else None

    ts_ok = None
    reader = ROOT / "tests" / "mcap_ts" / "read.js"
    if shutil.which("node") and (ROOT / "tests" / "mcap_ts" / "node_modules").exists():
        ts_ok = subprocess.run(["node", str(reader), str(log)], capture_output=True, timeout=300).returncode == 0
    checks = {
        "every intact frame logged exactly once": not missing and not extra and twice == 0,
        # the three disconnects, then the end of the run (the device gone for good)
        "three disconnects, three gaps closed": summary["reconnects"] == 3 and
        sum(g["end_s"] is not None for g in summary["gaps"]) == 3,
        "the reset counted": summary["device_resets"] >= 1,
        "no frame dropped by a full TX buffer": sum(truth["frames_dropped_tx_full"].values()) == 0,
        "memory flat (60 min within 10 % of 5 min)": bool(peak(5) and peak(60)) and peak(60) <= 1.1 * peak(5),
        "opens in @mcap/core": ts_ok if ts_ok is not None else "skipped (no node_modules)",
    }
    print(f"| soak: {d:g} s of device time at {args.speed:g}× in {wall:.0f} s | |")
    print("|---|---:|")
    print(f"| frames intact at the logger (reference receiver) | {sum(expected.values()):,} |")
    print(f"| messages in the MCAP (all channels, raw and stats included) | {records:,} |")
    print(f"| frames dropped by the device's full TX buffer | {sum(truth['frames_dropped_tx_full'].values())} |")
    print(f"| missing / extra / twice | {sum(missing.values())} / {sum(extra.values())} / {twice} |")
    print(f"| gaps / reconnects / device resets | {len(summary['gaps'])} / {summary['reconnects']} / "
          f"{summary['device_resets']} |")
    print(f"| crc / framing errors, lost (by seq) | {summary['crc_errors']} / {summary['framing_errors']}, "
          f"{summary['lost']} |")
    for m in (5, 30, 60):
        v = peak(m)
        print(f"| logger peak RSS by {m} min of device time | {'–' if v is None else f'{v / 1024:.1f} MiB'} |")
    for name, ok in checks.items():
        print(f"| {name} | {ok} |")
    print(json.dumps({"device_s": d, "speed": args.speed, "wall_s": round(wall, 1),
                      "intact": sum(expected.values()), "missing": sum(missing.values()),
                      "extra": sum(extra.values()), "gaps": len(summary["gaps"]),
                      "rss_mib": {m: (peak(m) or 0) / 1024 for m in (5, 30, 60)}, "checks": checks}))
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        for f in (cap, Path(str(cap) + ".json"), log):
            shutil.copy(f, args.keep / f.name)
    shutil.rmtree(work, ignore_errors=True)
    if sim.returncode != 0:
        print(sim_err[-2000:], file=sys.stderr)
    failed = [k for k, ok in checks.items() if ok is False]
    if err and failed:
        print(err[-2000:], file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    os.environ.setdefault("COLUMNS", "120")
    sys.exit(main())
