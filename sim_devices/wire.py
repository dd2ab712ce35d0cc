"""The wire between a virtual device and the PC: the firmware's UART TX buffer and the
faults the wire injects (bytes dropped, bits flipped, bursts lost, line noise)."""

from __future__ import annotations

from collections import Counter

import numpy as np

from twr.link import Decoder

from .device import Device

TX_BUFFER = 2048  # bytes of the firmware's UART TX ring buffer
SLICE_S = 0.01  # device time run between two looks at the ring [s]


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
    """A device, its faults and its TX buffer; ``run(dt)`` runs the device, ``take(n)``
    gives the bytes it put out.

    ``tx`` holds every byte the device sent that nobody has taken yet; its last ``ring``
    bytes are still in the firmware's UART ring buffer, the rest are on the wire or in the
    host's receive buffer.  The UART drains the ring at ``drain_rate`` bytes per second of
    device time, so a host that reads late (a stalled or starved process) loses nothing
    that a real serial port would have kept; only a device that sends faster than its
    wire for longer than its ring holds drops frames."""

    def __init__(self, device: Device, faults: Faults, baud: int = 115200,
                 tx_buffer: int = TX_BUFFER) -> None:
        self.device, self.faults, self.baud, self.tx_buffer = device, faults, baud, tx_buffer
        self.drain_rate = baud / 10  # bytes per second of device time (8N1)
        self.tx = bytearray(faults.garbage(baud))
        self.ring = 0.0
        self._ring_dropped: Counter = Counter()
        # with faults on, a reference receiver decodes exactly the bytes put on the wire, so
        # the truth says what any correct receiver must count (a lost delimiter merges two
        # damaged frames into one error; frames lost after a message's last one are silent)
        self.receiver = Decoder() if faults.active else None
        if self.receiver is not None:
            self.receiver.feed(bytes(self.tx))

    def run(self, dt: float, bounded: bool = True) -> None:
        """Run ``dt`` of device time; ``bounded``: frames that find the ring full are dropped."""
        t0 = self.device.t
        for name, frame in self.device.advance(dt):
            data = self.faults.apply(name, frame)
            if bounded and self.ring + len(data) > self.tx_buffer:
                self._ring_dropped[name] += 1
                self.device.frames_dropped += 1
                continue
            self.tx += data
            if bounded:
                self.ring += len(data)
            if self.receiver is not None:
                self.receiver.feed(data)
        self.ring = max(0.0, self.ring - self.drain_rate * (self.device.t - t0))

    @property
    def dropped_tx(self) -> Counter:
        """Frames lost to a full TX queue, by message: the firmware's (its UART at the baud
        could not keep up) and the ring's here (a reader slower than the wire)."""
        return Counter(self.device.fw.dropped) + self._ring_dropped

    def catch_up(self, device_time: float) -> None:
        """Run the device (TX ring bounded) until ``device_time`` [s], in whole 1 ms ticks,
        the UART draining the ring as it goes."""
        while device_time - self.device.t >= 1e-3:
            self.run(min(SLICE_S, device_time - self.device.t))

    @property
    def sent(self) -> int:
        """How many of ``tx``'s bytes have left the ring (a reader can have them)."""
        return len(self.tx) - int(self.ring + 0.999)

    def take(self, n: int | None = None) -> bytes:
        n = len(self.tx) if n is None else min(n, len(self.tx))
        out = bytes(self.tx[:n])
        del self.tx[:n]
        self.ring = min(self.ring, len(self.tx))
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
