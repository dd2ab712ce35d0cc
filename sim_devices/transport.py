"""The ``sim:`` port scheme: a virtual device inside the calling process.

Registered with :mod:`twr.link.transport` through the ``twr.transports`` entry point (see
``pyproject.toml``), so ``twr log sim:twip?seed=3`` works while ``twr.link`` never imports
this package.
"""

from __future__ import annotations

from twr.link.transport import Disconnected, Transport

from twr.common.errors import UserError

from .ports import SimPort


class SimTransport(Transport):
    """``sim:<device>?<options>`` (:func:`twr.sim_devices.ports.make_link` lists them)."""

    def __init__(self, port: str, baud: int = 115200) -> None:
        self.port = port
        try:
            self.sim = SimPort(port)
        except (UserError, ValueError, KeyError) as e:
            raise UserError(f"{port}: {e}") from None

    def read(self, timeout: float) -> bytes:
        self.sim.timeout = timeout
        try:
            return self.sim.read(65536)
        except OSError as e:
            raise Disconnected(f"{self.port}: {e}") from None

    def write(self, data: bytes) -> None:
        try:
            self.sim.write(data)
        except OSError as e:
            raise Disconnected(f"{self.port}: {e}") from None

    def close(self) -> None:
        self.sim.close()
