"""Logger throughput: `twr log`'s pipeline into MCAP beside the mcap library's own writer.

    python benchmarks/bench_logger.py [--messages N] [--skip-live-port]

Workload: a twip stream of N messages (imu_raw-heavy, the device's own mix) held in
memory and served by a transport in 4 KiB reads, so the port is not the bottleneck.

* twr, table off / on: Session (decode, clock, stats) -> McapLog (JSON, /raw, /link/stats,
  zstd chunks flushed every second), the rich live table rendered 4x a second when on.
* peer: the same messages, already JSON-encoded, written with `mcap.writer.Writer`
  (zstd) and nothing else: the floor any MCAP logger in Python stands on.

CPU per 1,000 messages/s = the share of one core the logger needs at that rate.
A last row runs the real thing: `twr sim twip` at 1 kHz imu_raw on a pty and `twr log`
on it, and reads the logger's CPU from its rusage (reads block in select: no busy
polling); a 13 s run minus a 3 s run, so start-up cancels out.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rich.console import Console

ROOT = Path(__file__).resolve().parent.parent

from twr.cli import log as logcmd  # noqa: E402
from twr.link import logger  # noqa: E402
from twr.link.mcaplog import McapLog  # noqa: E402
from twr.link.session import Session  # noqa: E402
from twr.link.streams import INSTALL_LIVE  # noqa: E402
from twr.link.transport import Transport  # noqa: E402
from twr.sim_devices.ports import make_link  # noqa: E402

from twr import link  # noqa: E402

READ = 4096


class MemoryTransport(Transport):
    def __init__(self, data: bytes) -> None:
        self.port, self.data, self.pos = "memory:", data, 0

    def read(self, timeout: float) -> bytes:
        out = self.data[self.pos:self.pos + READ]
        self.pos += len(out)
        return out

    def write(self, data: bytes) -> None:
        pass

    def close(self) -> None:
        pass


def twip_stream(n_messages: int) -> bytes:
    lk = make_link("twip", {"seed": "1"})
    dec, out, count = link.Decoder(), bytearray(), 0
    while count < n_messages:
        lk.run(0.5, bounded=False)
        data = lk.take()
        count += len(dec.feed(data))
        out += data
    return bytes(out)


class FoxgloveViewer(threading.Thread):
    """A viewer on the Foxglove stream: subscribes to every channel advertised and reads."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url = url
        self.ready = threading.Event()
        self.received = 0
        self.stop = False

    def run(self) -> None:
        from websockets.sync.client import connect

        subscribed: set[int] = set()
        with connect(self.url, subprotocols=["foxglove.sdk.v1"]) as ws:
            while not self.stop:
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except Exception:  # noqa: BLE001 — the server stopped
                    return
                if isinstance(frame, str):
                    op = json.loads(frame)
                    self.ready.set()
                    if op["op"] == "advertise":
                        new = [c["id"] for c in op["channels"] if c["id"] not in subscribed]
                        subscribed.update(new)
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": i, "channelId": i} for i in new]}))
                else:
                    self.received += 1

    def close(self) -> None:
        self.stop = True
        self.join(timeout=5)


def run_twr(data: bytes, path: Path, live: bool, foxglove: str | None = None) -> tuple[float, float, int]:
    """(wall s, cpu s, messages) for the whole stream through Session -> McapLog;
    ``foxglove``: None, "server" (no client) or "client" (one viewer subscribed to all)."""
    taps, viewer = [], None
    if foxglove:
        from twr.link.streams import FoxgloveTap

        tap = FoxgloveTap("127.0.0.1:0")
        taps.append(tap)
        if foxglove == "client":
            viewer = FoxgloveViewer(tap.url)
            viewer.start()
            viewer.ready.wait(10)
    s = Session("memory:", opener=lambda port, baud: MemoryTransport(data), heartbeat_s=3600)
    t0, c0 = time.perf_counter(), time.process_time()
    s.open()
    log = McapLog(path, "twip", {"port": "memory:"}, taps=taps)
    console = Console(file=io.StringIO(), width=120, force_terminal=True)
    next_table = next_stats = time.perf_counter()
    while True:
        chunk = s.poll(0)
        if chunk is None:
            break
        log.chunk(chunk, s.clock.to_host_ns)
        now = time.perf_counter()
        if now >= next_stats:
            log.stats(logger.stats_record(s, {}), time.time_ns())
            next_stats = now + 1.0
        if live and now >= next_table:
            console.print(logcmd._live_table(s, {}, path, now - t0))
            next_table = now + 1 / logcmd.LIVE_REFRESH_HZ
        log.tick(time.time_ns())
    log.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if viewer is not None:
        viewer.close()
        print(f"(the Foxglove viewer received {viewer.received} of {log.messages} messages; "
              "the SDK drops the oldest for a viewer that lags)", file=sys.stderr)
    for tap in taps:
        tap.close()
    return wall, cpu, log.messages


def run_peer(docs: list[tuple[str, int, int, bytes]], path: Path) -> tuple[float, float, int]:
    t0, c0 = time.perf_counter(), time.process_time()
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start()
        channels: dict[str, int] = {}
        for name, seq, t_ns, data in docs:
            cid = channels.get(name)
            if cid is None:
                sid = w.register_schema(name, "jsonschema", b"{}")
                cid = channels[name] = w.register_channel(f"/twip/{name}", "json", sid)
            w.add_message(cid, log_time=t_ns, data=data, publish_time=t_ns, sequence=seq)
        w.finish()
    return time.perf_counter() - t0, time.process_time() - c0, len(docs)


def _log_cpu(port: str, seconds: float) -> tuple[float, int, float]:
    """(CPU s, frames, wall s) of one `twr log` run, from its rusage."""
    with tempfile.TemporaryDirectory() as d:
        log = subprocess.Popen([sys.executable, "-m", "twr", "log", port, "--baud", "921600",
                                "--out", f"{d}/x.mcap", "--duration", str(seconds), "--json",
                                "--quiet"], cwd=ROOT / "benchmarks", stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL)
        t0 = time.perf_counter()
        _, _, ru = os.wait4(log.pid, 0)
        wall = time.perf_counter() - t0
        frames = json.loads(log.stdout.read())["frames"]
    return ru.ru_utime + ru.ru_stime, frames, wall


def live_port_cpu(short: float = 3.0, long: float = 13.0) -> tuple[float, float]:
    """(CPU share of one core, messages/s) of `twr log` on a pty with imu_raw at 1 kHz:
    the difference of a long and a short run, so start-up and handshake cancel out."""
    sim = subprocess.Popen([sys.executable, "-m", "twr", "sim", "twip", "--baud", "921600"],
                           cwd=ROOT / "benchmarks", stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    port = sim.stdout.readline().split(" ", 1)[1].strip()
    try:
        import serial

        with serial.Serial(port, 921600) as p:  # ask the device for imu_raw at 1 kHz
            p.write(link.encode("set_stream_rate", {"msg_id": link.CATALOG["imu_raw"].msg_id,
                                                     "rate_hz": 1000.0}))
        cpu_s, _, _ = _log_cpu(port, short)
        cpu_l, frames, wall = _log_cpu(port, long)
    finally:
        sim.terminate()
        sim.wait()
    return (cpu_l - cpu_s) / (long - short), frames / wall


def _have_foxglove() -> bool:
    try:
        import foxglove  # noqa: F401
        import websockets  # noqa: F401
    except ImportError:
        return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=200_000)
    ap.add_argument("--skip-live-port", action="store_true", help="skip the 10 s pty row")
    args = ap.parse_args()
    data = twip_stream(args.messages)
    with tempfile.TemporaryDirectory() as d:
        rows = []
        for label, live, fox in (("twr log pipeline, live table off", False, None),
                                 ("twr log pipeline, live table on", True, None),
                                 ("  + --foxglove, no client", False, "server"),
                                 ("  + --foxglove, one client subscribed", False, "client")):
            if fox and not _have_foxglove():
                print(f"skipped {label!r}: {INSTALL_LIVE}", file=sys.stderr)
                continue
            wall, cpu, n = run_twr(data, Path(d) / "twr.mcap", live, fox)
            rows.append((label, n, wall, cpu))
        docs = []
        for m in link.Decoder().feed(data):
            docs.append((m.name, m.seq, m.t_us * 1000,
                         json.dumps({"seq": m.seq, "t_us": m.t_us, **m.fields},
                                    separators=(",", ":")).encode()))
        wall, cpu, n = run_peer(docs, Path(d) / "peer.mcap")
        rows.append(("peer: mcap Writer, JSON pre-encoded", n, wall, cpu))
    peer_rate = rows[-1][1] / rows[-1][2]
    print(f"{'pipeline':40s} {'messages':>9s} {'msg/s':>9s} {'CPU %/1k msg/s':>15s} {'vs peer':>8s}")
    for label, n, wall, cpu in rows:
        rate = n / wall
        print(f"{label:40s} {n:9d} {rate:9.0f} {100 * cpu / n * 1000:15.2f} {rate / peer_rate:7.2f}x")
    if not args.skip_live_port:
        share, rate = live_port_cpu()
        print(f"\n`twr log` on a pty, imu_raw at 1 kHz: {rate:.0f} messages/s received, "
              f"{100 * share:.1f} % of one core (rusage of a 13 s run minus a 3 s run)")
    print(f"\nmaxrss {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
