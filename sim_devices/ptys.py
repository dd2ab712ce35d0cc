"""A virtual device's wire on a pseudo-terminal: a UART (:class:`PtyEndpoint`) or a
USB-CAN adapter speaking Lawicel SLCAN (:class:`SlcanEndpoint`).  POSIX only (termios,
fcntl, tty); ``twr sim`` imports this module only for ``--pty`` and ``--can``.
"""

from __future__ import annotations

import errno
import fcntl
import os
import random
import select
import struct
import termios
import time
import tty

from twr.link.transport import CAN_ID_FROM_DEVICE, CAN_ID_TO_DEVICE

from .endpoints import READER_STALL_S, Endpoint

# One CAN 2.0A data frame with 8 data bytes: 44 bits of frame + 64 of data + 3 of
# interframe space, plus worst-case-ish bit stuffing (about one bit in eight).
CAN_BITS_PER_FULL_FRAME = 125
SLCAN_BITRATES = {"S0": 10_000, "S1": 20_000, "S2": 50_000, "S3": 100_000, "S4": 125_000,
                  "S5": 250_000, "S6": 500_000, "S7": 800_000, "S8": 1_000_000}
SLCAN_LINE_MAX = 64  # longest SLCAN command ("T" + 8 id + dlc + 16 data + CR = 27) with room


class _Pty(Endpoint):
    """A raw pseudo-terminal pair; the PC opens the slave path like a USB-serial port."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)

    def _read(self, timeout: float) -> bytes:
        r, _, _ = select.select([self.master], [], [], timeout)
        if not r:
            return b""
        try:
            return os.read(self.master, 4096)
        except OSError:  # EIO while no process holds the slave open
            return b""

    def close(self) -> None:
        os.close(self.master)
        os.close(self.slave)


class PtyEndpoint(_Pty):
    """The device's UART on a pseudo-terminal.  A PC that sets another baud rate on the
    port reads garbage, as it would from a real UART."""

    connected = True

    def __init__(self, baud: int) -> None:
        super().__init__()
        self._garble = random.Random(baud)
        self._speed = None
        self.set_line_baud(baud)
        if self._speed is not None:  # the port opens at the device's rate, as a USB bridge would
            attrs = termios.tcgetattr(self.slave)
            attrs[4] = attrs[5] = self._speed
            termios.tcsetattr(self.slave, termios.TCSANOW, attrs)
        self._attrs0 = termios.tcgetattr(self.slave)

    def opened(self) -> bool:
        """Whether a program has opened and configured the port (pyserial sets the line
        settings on open), which resets an Arduino through DTR."""
        try:
            return termios.tcgetattr(self.slave) != self._attrs0
        except termios.error:
            return False

    def set_line_baud(self, baud: int) -> None:
        """The device side's UART rate (an HC-05 changes it between AT and data mode)."""
        self.payload_rate = baud / 10  # 8N1: ten bit times per byte
        self._speed = getattr(termios, f"B{baud}", None)

    @property
    def announce(self) -> str:
        return self.path

    def _baud_mismatch(self) -> bool:
        if self._speed is None:
            return False
        try:
            return termios.tcgetattr(self.slave)[5] != self._speed
        except termios.error:
            return False

    def send(self, data: bytes, block: bool) -> int:
        if self._baud_mismatch():  # framing at the wrong bit time: noise, no delimiters
            data = bytes(self._garble.randrange(1, 256) for _ in data)
        return _write_fd(self.master, data, block)

    def close(self) -> None:
        _drain(self.slave)
        super().close()

    def poll(self, timeout: float) -> bytes:
        return self._read(timeout)


class SlcanEndpoint(_Pty):
    """A USB-CAN adapter speaking Lawicel SLCAN on a pseudo-terminal, with the device on its
    CAN bus.  The device's byte stream travels in standard frames with id
    ``CAN_ID_FROM_DEVICE`` (8 bytes each); the PC's bytes in frames to ``CAN_ID_TO_DEVICE``.

    Commands answered (Lawicel CAN232/CANUSB manual): ``Sn`` bit rate, ``sxxyy`` BTR, ``O``
    open, ``L`` listen-only, ``C`` close, ``V`` and ``v`` versions, ``N`` serial number,
    ``F`` status flags, ``Zn`` timestamps, ``Mxxxxxxxx``/``mxxxxxxxx`` acceptance filter,
    ``tiiildd…``/``Tiiiiiiiildd…`` transmit (answered ``z``/``Z``).  OK is CR, error BEL.
    """

    def __init__(self) -> None:
        super().__init__()
        self.bitrate = 500_000
        self.state = "closed"  # closed | open | listen
        self._line = bytearray()
        self.frames_to_pc = self.frames_from_pc = self.errors = 0

    @property
    def announce(self) -> str:
        return f"can:slcan:{self.path}"

    @property
    def payload_rate(self) -> float:
        return self.bitrate / CAN_BITS_PER_FULL_FRAME * 8

    def set_line_baud(self, baud: int) -> None:
        pass  # the CAN bit rate (``Sn``) sets the pace

    @property
    def connected(self) -> bool:
        return self.state != "closed"

    def close(self) -> None:
        _drain(self.slave)
        super().close()

    def send(self, data: bytes, block: bool) -> int:
        if self.state == "closed" or not data:
            return len(data)  # the adapter is off the bus: nothing of the device reaches the PC
        lines = []
        for i in range(0, len(data), 8):
            chunk = data[i:i + 8]
            lines.append(f"t{CAN_ID_FROM_DEVICE:03X}{len(chunk)}{chunk.hex().upper()}\r")
        self.frames_to_pc += len(lines)
        wire = "".join(lines).encode()
        return -(-_write_fd(self.master, wire, block) * len(data) // len(wire))  # payload share

    def poll(self, timeout: float) -> bytes:
        raw = self._read(timeout)
        to_device = bytearray()
        answers = bytearray()
        for b in raw:
            if b in (0x0D, 0x0A):
                if self._line:
                    answer, payload = self._command(bytes(self._line).decode("ascii", "replace"))
                    answers += answer
                    to_device += payload
                self._line.clear()
            elif len(self._line) < SLCAN_LINE_MAX:
                self._line.append(b)
        if answers:
            _write_fd(self.master, bytes(answers), True)
        return bytes(to_device)

    def _command(self, cmd: str) -> tuple[bytes, bytes]:
        ok, err = b"\r", b"\a"
        c = cmd[0]
        if c == "S" and cmd in SLCAN_BITRATES and self.state == "closed":
            self.bitrate = SLCAN_BITRATES[cmd]
            return ok, b""
        if c == "s" and len(cmd) == 5 and self.state == "closed":
            return ok, b""
        if c in "OL" and len(cmd) == 1 and self.state == "closed":
            self.state = "open" if c == "O" else "listen"
            return ok, b""
        if cmd == "C":
            if self.state == "closed":
                self.errors += 1
                return err, b""
            self.state = "closed"
            return ok, b""
        if cmd == "V":
            return b"V1013\r", b""
        if cmd == "v":
            return b"vTWR1\r", b""
        if cmd == "N":
            return b"NTW01\r", b""
        if cmd == "F" and self.state != "closed":
            return b"F00\r", b""
        if c == "Z" and cmd in ("Z0", "Z1"):
            return ok, b""
        if c in "Mm" and len(cmd) == 9:
            return ok, b""
        if c in "tT" and self.state == "open":
            frame = _parse_data_frame(cmd)
            if frame is None:
                self.errors += 1
                return err, b""
            can_id, data = frame
            self.frames_from_pc += 1
            return (b"z\r" if c == "t" else b"Z\r"), (data if can_id == CAN_ID_TO_DEVICE else b"")
        self.errors += 1
        return err, b""

def _drain(slave: int, timeout: float = 0.5) -> None:
    """Give a reader up to ``timeout`` s to take what is still queued for it before the
    port vanishes (closing the master discards it)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            waiting = struct.unpack("i", fcntl.ioctl(slave, termios.FIONREAD, b"\0" * 4))[0]
        except OSError:
            return
        if waiting == 0:
            return
        time.sleep(0.01)


def _parse_data_frame(cmd: str) -> tuple[int, bytes] | None:
    n_id = 3 if cmd[0] == "t" else 8
    try:
        can_id = int(cmd[1:1 + n_id], 16)
        dlc = int(cmd[1 + n_id])
        data = bytes.fromhex(cmd[2 + n_id:2 + n_id + 2 * dlc])
    except (ValueError, IndexError):
        return None
    if dlc > 8 or len(data) != dlc or len(cmd) != 2 + n_id + 2 * dlc:
        return None
    return can_id, data


def _write_fd(fd: int, data: bytes, block: bool) -> int:
    """Write to a pty master; returns the bytes not written.  Like a UART with nobody
    listening, bytes the reader's buffer cannot take are lost on the wire (the capture
    keeps them); with ``block`` the write waits for the reader, but never more than
    ``READER_STALL_S`` without progress (a reader that takes nothing is not reading)."""
    view = memoryview(data)
    stall_end = time.monotonic() + READER_STALL_S
    while view:
        try:
            n = os.write(fd, view)
        except BlockingIOError:
            if not block or time.monotonic() > stall_end:
                break
            select.select([], [fd], [], 0.01)
            continue
        except OSError as e:
            if e.errno == errno.EIO:
                break
            raise
        view = view[n:]
        stall_end = time.monotonic() + READER_STALL_S
    return len(view)
