"""`twr recover` on a damaged log, beside mcap's own StreamReader (issue #29 item 3).

Logs a virtual twip for 10 s in real time (`twr log sim:twip`, as `twr demo` does), flips 100 bytes at each offset,
and for each damaged copy counts the messages the peer reads before it stops (mcap's
StreamReader with CRC checks, what `twr recover` did before) and the messages `twr
recover` writes into its finished file, with the time each took.  Ground truth: the
intact log's count.

    python benchmarks/bench_recover.py [--offsets 50000,60000,100000,150000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from io import BytesIO
from pathlib import Path


def _peer(data: bytes) -> int:
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    n = 0
    try:
        for rec in StreamReader(BytesIO(data), validate_crcs=True).records:
            n += isinstance(rec, Message)
    except Exception:  # noqa: BLE001 — where the peer stops
        pass
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--offsets", default="50000,60000,100000,150000")
    args = ap.parse_args()
    from mcap.reader import make_reader

    from twr.link.mcaprescue import recover

    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "run.mcap"
        subprocess.run([sys.executable, "-m", "twr", "log", "sim:twip", "--out", str(log),
                        "--duration", "10", "--quiet"], check=True)
        intact = log.read_bytes()
        total = sum(1 for _ in make_reader(BytesIO(intact)).iter_messages())
        print(f"intact log: {len(intact):,} bytes, {total:,} messages\n")
        print("| 100 bytes flipped at | StreamReader (stops) | twr recover | skipped | peer ms | twr ms |")
        print("|---:|---:|---:|---|---:|---:|")
        for off in (int(x) for x in args.offsets.split(",")):
            data = bytearray(intact)
            for i in range(off, min(off + 100, len(data))):
                data[i] ^= 0xFF
            broken = Path(d) / "broken.mcap"
            broken.write_bytes(bytes(data))
            t = time.perf_counter()
            peer = _peer(bytes(data))
            t_peer = time.perf_counter() - t
            t = time.perf_counter()
            res = recover(broken, Path(d) / "fixed.mcap")
            t_twr = time.perf_counter() - t
            kept = sum(res["messages"].values())
            skipped = "; ".join(f"{s.length:,} B at {s.offset:,}" for s in res["skipped"]) or "nothing"
            print(f"| {off:,} | {peer:,} | {kept:,} | {skipped} | {1000 * t_peer:.0f} | {1000 * t_twr:.0f} |")


if __name__ == "__main__":
    main()
