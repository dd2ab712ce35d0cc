"""The link as ``twr check`` reads it: each message with its device time, judged from the
last command on, every wait with a host deadline over the device time it asks for."""

from __future__ import annotations

import time
from typing import Callable

from twr.common.errors import UserError
from twr.link.catalog import CATALOG
from twr.link.session import Session

HOST_SLACK_S = 20.0    # the host's deadline over a step's device time (a loaded PC, a slow link)


class BenchLink:
    """The session's messages with their device times [s], from the last command on: what a
    port's buffers held from before it (a virtual robot run ahead, an OS queue) is not
    judged."""

    def __init__(self, session: Session, stop: Callable[[], bool]) -> None:
        self.s, self.stop = session, stop
        self.since: float | None = None  # the device time of the last command's ack

    def _chunks(self, deadline: float):
        while time.monotonic() < deadline:
            if self.stop():
                raise KeyboardInterrupt
            chunk = self.s.poll(0.02)
            if self.s.ended:
                raise UserError(f"{self.s.port}: the link ended ({self.s.ended})")
            if chunk is not None:
                yield chunk

    def collect(self, names: set[str], device_s: float, until: Callable[[list], bool] | None = None):
        """(t_s, name, fields) of ``names`` over ``device_s`` of device time from the last
        command or collection (or until ``until(rows)`` holds), within a host deadline; the
        next collection starts where this one ended."""
        rows: list = []
        for chunk in self._chunks(time.monotonic() + device_s + HOST_SLACK_S):
            for m, dev_us in zip(chunk.messages, chunk.device_us):
                t = dev_us * 1e-6
                if self.since is None:
                    self.since = t
                if t < self.since:
                    continue
                done = t - self.since >= device_s
                if m.name in names and not done:
                    rows.append((t, m.name, m.fields))
                    done = until is not None and until(rows)
                if done:
                    self.since = t
                    return rows
        return rows

    def command(self, name: str, **fields) -> str:
        """Send a command and wait for its ack; what the device sends after it is judged."""
        status = self.s.command(name, fields, timeout=2.0)["status"]
        self.since = self.s.reply_device_us * 1e-6
        return status

    def rate(self, name: str, hz: float) -> None:
        self.command("set_stream_rate", msg_id=CATALOG[name].msg_id, rate_hz=hz)

    def bench(self, step: str) -> None:
        self.command("bench_step", step=step)
