"""A live session with a firmware that prints lines (Arduino Serial Plotter, Teleplot,
JSON lines): no handshake and no commands, the same reconnects as twr's protocol."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from twr.common.errors import UserError

from .clock import DeviceClock
from .prints import PRINT_DIALECTS, PrintParser, Sample
from .reconnect import Gap, _Reconnecting
from .session import HELLO_TIMEOUT_S, NoAnswer
from .transport import Disconnected, Transport, has_baud, open_transport


@dataclass
class PrintChunk:
    """Bytes read at once, when they arrived, and the samples and console lines in them."""

    raw: bytes
    host_ns: int
    items: list = field(default_factory=list)        # prints.Sample | prints.Console
    device_us: list = field(default_factory=list)    # per item: unwrapped firmware time or None


class PrintSession(_Reconnecting):
    """A firmware that prints lines (``plotter``, ``teleplot``, ``jsonl``): no handshake,
    no commands; reconnects like :class:`Session`.  ``hello`` is made up from ``robot``."""

    def __init__(self, port: str, dialect: str, *, robot: str = "device", baud: int = 115200,
                 reconnect: bool = True, first_line_timeout_s: float = HELLO_TIMEOUT_S,
                 transport: Transport | None = None, initial: bytes = b"",
                 opener=open_transport) -> None:
        if dialect not in PRINT_DIALECTS:
            raise ValueError(f"{dialect!r} is not a print dialect")
        self.port, self.baud, self.dialect, self.reconnect = port, baud, dialect, reconnect
        self.timeout_s = first_line_timeout_s
        self.parser = PrintParser(dialect)
        self.clock = DeviceClock()
        self.transport = transport
        self._opener = opener
        self._initial = initial
        self.hello = {"robot": robot, "board": "unknown", "firmware": f"{dialect} prints",
                      "protocol": None, "serial": ""}
        self.gaps: list[Gap] = []
        self.reconnects = 0
        self.ended: str | None = None
        self.last_frame_ns: int | None = None
        self.device_state = None
        self.latest: dict[str, dict] = {}
        self._backlog: list[PrintChunk] = []
        self._retry = 0
        self._retry_at = 0.0

    def open(self) -> dict:
        """Open the port (unless handed one) and wait for the first line.  Raises UserError."""
        if self.transport is None:
            self.transport = self._opener(self.port, self.baud)
        if self._initial:
            self._backlog.append(self._chunk(self._initial))
            self._initial = b""
        deadline = time.monotonic() + self.timeout_s
        while not self.parser.stats.lines:
            now = time.monotonic()
            if now >= deadline:
                self.close()
                got = self.parser.stats.bytes
                baud = f" at {self.baud} baud" if has_baud(self.port) else ""
                hint = "the baud rate (--baud), " if has_baud(self.port) else ""
                raise NoAnswer(f"no {self.dialect} lines in {self.timeout_s:g} s on {self.port}{baud} "
                               f"({got} bytes): check {hint}the --dialect and that the firmware prints")
            try:
                raw = self.transport.read(min(0.05, deadline - now))
            except Disconnected as e:
                self.close()
                raise UserError(f"{self.port} went away before the first line ({e})") from None
            if raw:
                self._backlog.append(self._chunk(raw))
        return self.hello

    def _chunk(self, raw: bytes) -> PrintChunk:
        now = time.time_ns()
        items = self.parser.feed(raw)
        chunk = PrintChunk(raw, now, items)
        for it in items:
            dev = None
            if isinstance(it, Sample):
                self.latest[it.channel] = it.fields
            if isinstance(it, Sample) and it.device_us is not None:
                dev = self.clock.unwrap(max(0, it.device_us))
                self.clock.arrival(dev, now)
            chunk.device_us.append(dev)
        if items:
            self.last_frame_ns = now
        return chunk

    def _read_live(self, timeout: float) -> PrintChunk | None:
        try:
            raw = self.transport.read(timeout)
        except Disconnected as e:
            self._lost_port(str(e))
            return None
        return self._chunk(raw) if raw else None

    def _flush_decoder(self) -> None:
        self.parser.reset_stream()

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()
            self.transport = None

    def stats(self) -> dict:
        s = self.parser.stats.as_dict(self.dialect)
        now = time.time_ns()
        s.update({"reconnects": self.reconnects, "gaps": len(self.gaps), "rtt_ms": None,
                  "rtt_min_ms": None, "link_state": self.link_state, "device_state": None,
                  "age_s": None if self.last_frame_ns is None else (now - self.last_frame_ns) / 1e9,
                  "clock_drift_ppm": 0.0, "device_resets": self.clock.resets})
        return s
