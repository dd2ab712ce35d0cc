"""Decode throughput of the twr codec beside pymavlink, measured in the same run.

    python benchmarks/bench_codec.py [--frames N]

Both sides decode ATTITUDE-like frames with a 28-byte payload (twr `attitude`,
MAVLink 2 ATTITUDE), streamed in 64-byte chunks; twr also decodes the whole
buffer at once into numpy columns (`link.decode_batch`).  pymavlink is needed
for the benchmark only (`pip install ".[bench]"`).
"""

from __future__ import annotations

import argparse
import math
import time

from twr import link


def _best(fn, repeat=3):
    best = math.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def twr_stream(n: int) -> bytes:
    return b"".join(link.encode("attitude", {"qw": 1.0, "qx": 0.001 * i, "qy": -0.5, "qz": 0.25,
                                             "roll": 0.1, "pitch": -0.2, "yaw": 3.0 + i * 1e-4},
                                 seq=i, t_us=i * 10_000) for i in range(n))


def mavlink_stream(n: int):
    from pymavlink.dialects.v20 import common as mavlink2

    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = []
    for i in range(n):
        msg = mavlink2.MAVLink_attitude_message(i * 10, 0.1, -0.2, 3.0 + i * 1e-4, 0.01, 0.02, 0.03)
        frames.append(msg.pack(mav))
    return b"".join(frames), mavlink2


def chunks(buf: bytes, size: int = 64):
    return [buf[i:i + size] for i in range(0, len(buf), size)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000, help="frames per streaming run")
    ap.add_argument("--batch-frames", type=int, default=1_000_000, help="frames in the batch run")
    args = ap.parse_args()
    n = args.frames

    buf = twr_stream(n)
    pieces = chunks(buf)

    def run_twr():
        dec = link.Decoder("binary")
        count = 0
        for p in pieces:
            count += len(dec.feed(p))
        return count

    rows = []
    t_twr, got = _best(run_twr)
    assert got == n, got
    rows.append(("twr Decoder, 64-B chunks", n, t_twr, len(buf)))

    try:
        mbuf, mavlink2 = mavlink_stream(n)
    except ImportError:
        mbuf = None
        print("pymavlink not installed: pip install '.[bench]' to measure the peer")
    t_mav = None
    if mbuf is not None:
        mpieces = chunks(mbuf)

        def run_mav():
            mav = mavlink2.MAVLink(None)
            mav.robust_parsing = True
            count = 0
            for p in mpieces:
                count += len(mav.parse_buffer(p) or ())
            return count

        t_mav, got = _best(run_mav, repeat=1)
        assert got == n, got
        rows.append(("pymavlink parse_buffer, 64-B chunks", n, t_mav, len(mbuf)))

    nb = (args.batch_frames // n) * n
    big = buf * (nb // n)
    t_batch, res = _best(lambda: link.decode_batch(big))
    assert res.stats["frames"] == nb, res.stats
    rows.append(("twr decode_batch -> numpy columns", nb, t_batch, len(big)))

    print(f"{'decoder':38} {'frames':>9} {'s':>8} {'frames/s':>11} {'MB/s':>7} {'vs pymavlink':>13}")
    for name, frames, t, nbytes in rows:
        fps = frames / t
        ratio = f"{fps / (n / t_mav):.1f}x" if t_mav else "-"
        print(f"{name:38} {frames:9d} {t:8.3f} {fps:11,.0f} {nbytes / t / 1e6:7.1f} {ratio:>13}")
    print(f"frame sizes on the wire: twr {len(buf) / n:.0f} B, mavlink {len(mbuf) / n:.0f} B"
          if mbuf else "")


if __name__ == "__main__":
    main()
