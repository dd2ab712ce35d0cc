"""Where a virtual device meets the PC: fault injection, a TX buffer, and the ports.

* :class:`SimPort` — the in-process port behind ``sim:twip?seed=3&drop=0.01``; it quacks
  like ``serial.Serial`` (``read``, ``write``, ``in_waiting``, ``close``).
* :func:`serve` — the device on a pseudo-terminal, TCP or SLCAN endpoint, paced like the
  wire it sits on (an 8N1 UART at the given baud rate, or the CAN bit rate).
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections import Counter
from pathlib import Path
from urllib.parse import parse_qsl

import numpy as np
from twr.link import Decoder

from .device import Device

TX_BUFFER = 2048  # bytes of the firmware's UART TX ring buffer
BOOT_DELAY_S = 0.3  # --boot-on-open: bootloader time after the DTR reset


class Faults:
    """Per-frame fault injection; every altered frame is counted per message."""

    def __init__(self, seed: int = 0, drop_bytes: float = 0.0, flip_bits: float = 0.0,
                 burst_loss: float = 0.0, garbage_s: float = 0.0) -> None:
        self.rng = np.random.default_rng(seed + 7919)
        self.drop_bytes, self.flip_bits, self.burst_loss = drop_bytes, flip_bits, burst_loss
        self.garbage_s = garbage_s
        self.dropped: Counter = Counter()    # whole frames lost
        self.corrupted: Counter = Counter()  # frames with bytes dropped or bits flipped
        self.garbage_bytes = 0
        self._burst_left = 0

    def apply(self, name: str, frame: bytes) -> bytes:
        if self._burst_left > 0:
            self._burst_left -= 1
            self.dropped[name] += 1
            return b""
        if self.burst_loss and self.rng.random() < self.burst_loss:
            self._burst_left = int(self.rng.integers(2, 20)) - 1
            self.dropped[name] += 1
            return b""
        out = frame
        if self.drop_bytes:
            keep = self.rng.random(len(out)) >= self.drop_bytes
            if not keep.all():
                out = bytes(np.frombuffer(out, np.uint8)[keep])
        if self.flip_bits:
            bits = self.rng.random(len(out) * 8) < self.flip_bits
            if bits.any():
                arr = np.frombuffer(out, np.uint8).copy()
                arr ^= np.packbits(bits)
                out = arr.tobytes()
        if out != frame and not _still_intact(frame, out):
            self.corrupted[name] += 1
        return out

    @property
    def active(self) -> bool:
        return bool(self.drop_bytes or self.flip_bits or self.burst_loss or self.garbage_s)

    def garbage(self, baud: int) -> bytes:
        """Noise a module sends while it boots, before the first frame."""
        n = int(self.garbage_s * baud / 10)
        self.garbage_bytes = n
        return self.rng.integers(1, 256, n, dtype=np.uint8).tobytes()

    def as_dict(self) -> dict:
        return {"dropped": dict(self.dropped), "corrupted": dict(self.corrupted),
                "garbage_bytes": self.garbage_bytes,
                "settings": {"drop_bytes": self.drop_bytes, "flip_bits": self.flip_bits,
                             "burst_loss": self.burst_loss, "garbage_s": self.garbage_s}}


def _still_intact(frame: bytes, damaged: bytes) -> bool:
    """Whether a damaged frame still decodes to the same message (a lost CR in a text line)."""
    return Decoder().feed(damaged) == Decoder().feed(frame)


class Link:
    """A device, its faults and its TX buffer; ``pull(dt)`` gives the bytes it put out."""

    def __init__(self, device: Device, faults: Faults, baud: int = 115200,
                 tx_buffer: int = TX_BUFFER) -> None:
        self.device, self.faults, self.baud, self.tx_buffer = device, faults, baud, tx_buffer
        self.tx = bytearray(faults.garbage(baud))
        self.dropped_tx: Counter = Counter()
        # with faults on, a reference receiver decodes exactly the bytes put on the wire, so
        # the truth says what any correct receiver must count (a lost delimiter merges two
        # damaged frames into one error; frames lost after a message's last one are silent)
        self.receiver = Decoder() if faults.active else None
        if self.receiver is not None:
            self.receiver.feed(bytes(self.tx))

    def run(self, dt: float, bounded: bool = True) -> None:
        for name, frame in self.device.advance(dt):
            data = self.faults.apply(name, frame)
            if bounded and len(self.tx) + len(data) > self.tx_buffer:
                self.dropped_tx[name] += 1
                self.device.frames_dropped += 1
                continue
            self.tx += data
            if self.receiver is not None:
                self.receiver.feed(data)

    def catch_up(self, device_time: float) -> None:
        """Run the device (TX buffer bounded) until ``device_time`` [s], in whole 1 ms ticks."""
        dt = device_time - self.device.t
        if dt >= 1e-3:
            self.run(dt)

    def take(self, n: int | None = None) -> bytes:
        n = len(self.tx) if n is None else min(n, len(self.tx))
        out = bytes(self.tx[:n])
        del self.tx[:n]
        return out

    def truth(self) -> dict:
        t = self.device.truth()
        sent = t["frames_sent"]
        lost = Counter(self.faults.dropped) + Counter(self.faults.corrupted) + self.dropped_tx
        t["frames_dropped_tx_full"] = dict(self.dropped_tx)
        t["faults"] = self.faults.as_dict()
        t["frames_intact"] = {k: v - lost.get(k, 0) for k, v in sent.items()}
        t["baud"] = self.baud
        if self.receiver is not None:
            r = self.receiver.stats
            t["receiver"] = {k: r[k] for k in ("frames", "by_message", "crc_errors",
                                               "framing_errors", "lost")}
        return t


def parse_sim_url(url: str) -> tuple[str, dict]:
    """``sim:twip?seed=3&drop=0.01`` -> ("twip", {"seed": "3", "drop": "0.01"})."""
    body = url[len("sim:"):]
    kind, _, query = body.partition("?")
    return kind, dict(parse_qsl(query))


def make_link(kind: str, opts: dict) -> Link:
    """A Link from ``sim:`` query options (all optional): seed, dialect, trajectory, drop,
    flip, burst, garbage (s), baud, disturb (0…1 of the bounds 4.55–4.56), slope (deg),
    poses (how many poses `set_mode calibrate` turns it through; 0: it is never moved),
    decay (the motor rig's H-bridge: slow or coast), hold (1: the robot is held where it
    starts until set_mode run lets it go), controller (twip: smc or sofc; twmr: smc or pid;
    see ``twr sim --controller``),
    vanish (device time [s] at which the port goes away, as an unplugged cable)."""
    known = {"seed", "dialect", "trajectory", "drop", "flip", "burst", "garbage", "baud", "speed",
             "fast", "disturb", "slope", "poses", "vanish", "decay", "hold", "controller"}
    unknown = set(opts) - known
    if unknown:
        raise ValueError(f"unknown sim option(s) {', '.join(sorted(unknown))}; known: "
                         f"{', '.join(sorted(known))}")
    seed = int(opts.get("seed", 0))
    dev = Device(kind, seed=seed, dialect=opts.get("dialect"),
                 trajectory=opts.get("trajectory", "circle"),
                 disturbance=float(opts.get("disturb", 0)), slope_deg=float(opts.get("slope", 0)),
                 calibration_poses=int(opts.get("poses", 18)), decay=opts.get("decay", "slow"),
                 hold=opts.get("hold", "0") not in ("0", "", "false"),
                 controller=opts.get("controller", "smc"))
    faults = Faults(seed, float(opts.get("drop", 0)), float(opts.get("flip", 0)),
                    float(opts.get("burst", 0)), float(opts.get("garbage", 0)))
    return Link(dev, faults, int(opts.get("baud", 115200)))


class SimPort:
    """An in-process virtual device with the parts of ``serial.Serial`` the toolkit uses.

    Device time follows the wall clock (times ``speed``), or with ``fast=1`` advances
    50 ms per ``read`` call, as fast as the caller reads.
    """

    def __init__(self, url: str, timeout: float | None = 0.1) -> None:
        kind, opts = parse_sim_url(url)
        self.link = make_link(kind, opts)
        self.port = url
        self.timeout = timeout
        self.speed = float(opts.get("speed", 1.0))
        self.fast = opts.get("fast", "0") not in ("0", "false", "")
        self.vanish_s = float(opts["vanish"]) if "vanish" in opts else None
        self._t0 = time.monotonic()
        self.is_open = True

    def _pump(self) -> None:
        if self.fast:
            self.link.run(0.05, bounded=False)
            return
        self.link.catch_up((time.monotonic() - self._t0) * self.speed)

    @property
    def in_waiting(self) -> int:
        self._pump()
        return len(self.link.tx)

    def _check_open(self) -> None:
        if self.vanish_s is not None and self.link.device.t >= self.vanish_s:
            self.is_open = False
            raise OSError("the device vanished (vanish=…)")
        if not self.is_open:
            raise OSError("port is closed")

    def read(self, size: int = 1) -> bytes:
        self._check_open()
        deadline = time.monotonic() + (self.timeout or 0)
        while True:
            self._pump()
            if self.link.tx or self.timeout == 0 or time.monotonic() >= deadline:
                return self.link.take(size)
            time.sleep(0.002)

    def write(self, data: bytes) -> int:
        self._check_open()
        self.link.device.receive(bytes(data))
        return len(data)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.is_open = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_sidecar(capture: Path, truth: dict) -> None:
    from twr.common.files import atomic_write

    atomic_write(Path(str(capture) + ".json"), json.dumps(truth, indent=1).encode())


def _delivered(ranges: list, offset: int, n: int) -> None:
    """Note that ``n`` bytes from capture offset ``offset`` reached the reader."""
    if n <= 0:
        return
    if ranges and ranges[-1][1] == offset:
        ranges[-1][1] += n
    else:
        ranges.append([offset, offset + n])


def serve(link: Link, endpoint=None, *, speed: float = 1.0, fast: bool = False,
          duration: float | None = None, capture: Path | None = None,
          disconnect_at=None, hc05=None, boot_on_open: bool = False,
          reset_at=(), out=None) -> dict:
    """Run the device on an endpoint (``sim_devices.endpoints``; None: no port at all)
    until its duration ends, it is signalled, or ``disconnect_at`` (device time [s], one or a
    list) ends a port that cannot
    lose its client alone (a pty; a TCP listener drops the client and keeps serving).
    ``reset_at``: device times [s] at which the firmware resets (:meth:`Device.reset`).
    The truth's ``delivered`` lists the [start, end) byte ranges of the capture that
    reached a reader (the rest was lost on the wire: nobody connected, nobody reading)."""
    drops = sorted([disconnect_at] if isinstance(disconnect_at, (int, float)) else (disconnect_at or []))
    resets = sorted(reset_at or ())
    delivered: list[list[int]] = []
    out = out or sys.stdout
    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True

    cap = None
    written = lost_on_wire = 0
    old: dict = {}
    try:
        cap = open(capture, "wb") if capture else None  # a failed open leaves no handler behind
        old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        print(f"port: {endpoint.announce if endpoint is not None else 'none'}", file=out,
              flush=True)
        if boot_on_open:
            while not endpoint.opened() and not stop["flag"]:
                time.sleep(0.005)
            time.sleep(BOOT_DELAY_S)  # the device has not run yet: it boots now
        # the host loop wakes every few ms; at --speed X that is X times as much device time,
        # in which a real UART would have drained its ring buffer continuously
        link.tx_buffer = max(link.tx_buffer, int(TX_BUFFER * speed))
        last = t_start = time.monotonic()
        tokens = 0.0  # byte budget of the wire (a UART: baud / 10 bytes per second)
        reader = True  # --fast: someone takes the bytes (the last send lost none)
        while not stop["flag"]:
            dev_t = link.device.t
            if duration is not None and dev_t >= duration - 1e-9:
                rest = link.take()  # the UART finishes sending its TX buffer
                if rest and endpoint is not None:
                    lost = endpoint.send(rest, block=True)
                    _delivered(delivered, written, len(rest) - lost)
                    lost_on_wire += lost
                if rest and cap:
                    cap.write(rest)
                written += len(rest)
                break
            if drops and dev_t >= drops[0]:
                if endpoint is None or not endpoint.drop_client():
                    break
                drops.pop(0)
            if resets and dev_t >= resets[0]:
                link.device.reset()
                resets.pop(0)
            if fast:
                step = 0.05 if duration is None else min(0.05, duration - dev_t)
                link.run(step, bounded=False)
                data = link.take()
            else:
                now = time.monotonic()
                rate = hc05.baud / 10 if hc05 is not None else (
                    endpoint.payload_rate if endpoint is not None else link.baud / 10)
                tokens = min(tokens + (now - last) * rate, max(64.0, rate * 0.05))
                last = now
                if not link.tx:
                    tokens = min(tokens, 64.0)
                link.catch_up((now - t_start) * speed)
                data = link.take(int(tokens))
                tokens -= len(data)
            if hc05 is not None:
                data = hc05.to_pc(data, link.device.t)
                if endpoint is not None:
                    endpoint.set_line_baud(hc05.baud)
            if data:
                if endpoint is not None:
                    # --fast is paced by a reader while one takes the bytes, and runs as
                    # fast as the CPU allows (the bytes lost on the wire) while none does
                    lost = endpoint.send(data, block=fast and reader)
                    reader = lost == 0
                    lost_on_wire += lost
                    _delivered(delivered, written, len(data) - lost)
                if cap:
                    cap.write(data)
                written += len(data)
            if endpoint is not None:
                incoming = endpoint.poll(0 if fast else 0.002)
                if hc05 is not None and incoming:
                    incoming, answer = hc05.from_pc(incoming)
                    if answer:
                        endpoint.send(answer, block=True)
                if incoming:
                    link.device.receive(incoming)
            elif not fast:
                time.sleep(0.002)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        truth = link.truth()
        truth["bytes_written"] = written
        # bytes the wire lost because nobody read them in time (no client, full buffers)
        truth["bytes_lost_on_wire"] = lost_on_wire
        truth["delivered"] = delivered
        if cap:
            cap.close()
            write_sidecar(capture, truth)
        if endpoint is not None:
            endpoint.close()
    return truth
