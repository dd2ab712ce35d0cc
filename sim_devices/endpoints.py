"""The PC side of a virtual device's wire, over TCP (any platform); the pseudo-terminal
endpoints (Linux, macOS) are in :mod:`twr.sim_devices.ptys`.

Each endpoint moves bytes only (the device and its codec know nothing of it):
``send(data, block)`` puts device bytes on the wire, ``poll(timeout)`` returns bytes the
PC sent, ``payload_rate`` is how many device bytes per second the wire carries, and
``drop_client()`` is what ``--disconnect-at`` does to it.
"""

from __future__ import annotations

import select
from abc import ABC, abstractmethod
import socket
import time

# A blocking send waits for the reader, but a reader that takes nothing for this long is
# not reading: the rest is lost on the wire, as a UART's bytes are, and the device runs on
# (so `--fast` with nobody on the port ends, and a signal is seen within this time).
READER_STALL_S = 0.05


class Endpoint(ABC):
    """What every endpoint of :func:`twr.sim_devices.ports.serve` does; a subclass moves the
    bytes (``send``, ``poll``, ``close``) and says where it is (``announce``)."""

    announce = "none"
    payload_rate = 11520.0  # device bytes per second the wire carries (115200 baud 8N1)
    connected = True

    def opened(self) -> bool:
        """Whether a program has opened the port (the device boots then, ``--boot-on-open``)."""
        return True

    def set_line_baud(self, baud: int) -> None:
        """The device side's UART rate changed (an HC-05 between AT and data mode)."""
        self.payload_rate = baud / 10

    def drop_client(self) -> bool:
        """What ``--disconnect-at`` does: drop the client and keep serving (True), or end
        the run, for a port that cannot lose its client alone (False)."""
        return False

    @abstractmethod
    def send(self, data: bytes, block: bool) -> int:
        """Put device bytes on the wire; the number lost (nobody reading, a full buffer)."""

    @abstractmethod
    def poll(self, timeout: float) -> bytes:
        """Bytes the PC sent, waiting up to ``timeout`` s."""

    def close(self) -> None:
        pass


class TcpEndpoint(Endpoint):
    """A TCP listener (a serial-to-WiFi bridge in front of the robot); one client at a time,
    and a new one is accepted after the previous one leaves."""

    def __init__(self, host: str, port: int, baud: int, on_connect=None) -> None:
        self.server = socket.create_server((host, port))
        self.server.setblocking(False)
        self.host, self.port = self.server.getsockname()[:2]
        self.client: socket.socket | None = None
        self.payload_rate = baud / 10
        self.on_connect = on_connect
        self.connections = 0

    @property
    def announce(self) -> str:
        return f"socket://{self.host}:{self.port}"

    def set_line_baud(self, baud: int) -> None:
        pass  # the bridge's WiFi side sets the pace, not the UART behind it

    @property
    def connected(self) -> bool:
        return self.client is not None

    def _accept(self, timeout: float) -> None:
        r, _, _ = select.select([self.server], [], [], timeout)
        if r:
            try:
                self.client, _ = self.server.accept()
            except BlockingIOError:
                return
            self.client.setblocking(False)
            self.client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.connections += 1
            if self.on_connect is not None:
                self.on_connect()

    def send(self, data: bytes, block: bool) -> int:
        if self.client is None:
            return len(data)  # nobody listening: the bytes are lost on the wire
        view = memoryview(data)
        stall_end = time.monotonic() + READER_STALL_S
        while view:
            try:
                view = view[self.client.send(view):]
                stall_end = time.monotonic() + READER_STALL_S
            except BlockingIOError:
                if not block or time.monotonic() > stall_end:
                    break
                select.select([], [self.client], [], 0.01)
            except OSError:
                self.drop_client()
                break
        return len(view)

    def poll(self, timeout: float) -> bytes:
        if self.client is None:
            self._accept(timeout)
            return b""
        r, _, _ = select.select([self.client], [], [], timeout)
        if not r:
            return b""
        try:
            data = self.client.recv(4096)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:  # orderly close or reset by the PC
            self.drop_client()
        return data

    def drop_client(self) -> bool:
        if self.client is not None:
            self.client.close()
            self.client = None
        return True

    def close(self) -> None:
        self.drop_client()
        self.server.close()
