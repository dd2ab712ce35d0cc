"""What both live sessions (:class:`~twr.link.session.Session` for twr's protocol,
:class:`~twr.link.printsession.PrintSession` for a firmware that prints) do after a
disconnect: reopen the same port string with back-off and record the gap."""

from __future__ import annotations

import time
from dataclasses import dataclass

from twr.common.errors import UserError

from .transport import Transport

BACKOFF_S = (0.1, 0.2, 0.5, 1.0, 2.0)  # reconnect delays; the last one repeats


@dataclass
class Gap:
    start_ns: int
    end_ns: int | None
    reason: str


class _Reconnecting:
    """What both sessions do after a disconnect: reopen the same port string with back-off,
    close the gap it recorded, and say how the link stands.  Each session reads a live
    port in its own ``_read_live(timeout)``."""

    port: str
    baud: int
    transport: Transport | None
    gaps: list
    ended: str | None

    def _try_reconnect(self, timeout: float) -> None:
        wait = self._retry_at - time.monotonic()
        if wait > 0:
            time.sleep(min(wait, timeout))
            return
        try:
            self.transport = self._opener(self.port, self.baud)
        except UserError:
            self._retry += 1
            self._retry_at = time.monotonic() + BACKOFF_S[min(self._retry, len(BACKOFF_S) - 1)]
            return
        self.reconnects += 1
        self.gaps[-1].end_ns = time.time_ns()
        self._reconnected()

    def _lost_port(self, why: str) -> None:
        """The port went away: close it, record the gap, forget the half-read frame or line,
        and either end (no ``reconnect``) or retry with back-off."""
        self.close()
        self.gaps.append(Gap(time.time_ns(), None, why))
        self._flush_decoder()
        if not self.reconnect:
            self.ended = f"the device went away ({why})"
        self._retry = 0
        self._retry_at = time.monotonic() + BACKOFF_S[0]

    def _flush_decoder(self) -> None:
        """A hook: what a disconnect cuts short in the parser."""

    def _reconnected(self) -> None:
        """A hook: what a new connection resets."""

    def poll(self, timeout: float = 0.05):
        """The next chunk (None if nothing came within ``timeout``).  Never raises on a
        disconnect: with ``reconnect`` it reopens the port with back-off, otherwise it sets
        ``ended`` and returns None from then on."""
        if self._backlog:
            return self._backlog.pop(0)
        if self.ended:
            time.sleep(timeout)
            return None
        if self.transport is None:
            self._try_reconnect(timeout)
            return None
        return self._read_live(timeout)

    @property
    def link_state(self) -> str:
        """``connected``, ``disconnected — retrying (attempt n)``, or why it ended."""
        if self.ended:
            return self.ended
        if self.transport is None and self.gaps:
            return f"disconnected — retrying (attempt {self._retry + 1})"
        return "connected" if self.transport is not None else "not connected"
