"""Transports: one small interface that moves bytes, and a port string that picks one.

=============================  ==============================================
port string                    transport
=============================  ==============================================
``/dev/ttyUSB0``, ``COM7``     :class:`SerialTransport` (pyserial)
``/dev/rfcomm0``               the same: an HC-05 bound with BlueZ ``rfcomm``
``socket://host:port``         :class:`SocketTransport` (a TCP stream)
``rfc2217://host:port``, ...   :class:`SerialTransport` via ``serial_for_url``
``can:slcan:/dev/pts/4``       :class:`CanTransport` (python-can ``slcan``)
``can:socketcan:can0``         :class:`CanTransport` (any python-can interface)
``sim:twip?seed=3``            a virtual device in this process (``twr.sim_devices``,
                               registered as the ``sim`` scheme through an entry point)
=============================  ==============================================

``read(timeout)`` blocks in the OS (select/poll inside pyserial or python-can) for at
most ``timeout`` seconds and returns ``b""`` when nothing came; a port that vanishes
raises :class:`Disconnected` from ``read`` or ``write``, never a crash.
"""

from __future__ import annotations

import errno
import os
import re
import select
import socket
import time
from abc import ABC, abstractmethod
from urllib.parse import urlsplit

from twr.common.errors import UserError

# The byte stream on a CAN bus travels in standard frames of up to 8 bytes with these
# ids (PC <- device, PC -> device); a device on the bus uses the same two.
CAN_ID_FROM_DEVICE = 0x1F0
CAN_ID_TO_DEVICE = 0x1F1
CAN_DEFAULT_BITRATE = 500_000
CAN_DRAIN_MAX = 256  # frames taken per read after the first, so one read stays short
# While data flows, let this much gather before each read: one wake-up per batch instead of
# per frame keeps a 1 kHz stream under 5 % of a core (bench_logger), for 10 ms of latency.
COALESCE_S = 0.010
TCP_CONNECT_TIMEOUT_S = 3.0
READ_MAX = 1 << 16  # bytes taken per read: 0.1 s of a 5 Mbit/s stream


class Disconnected(Exception):
    """The port went away (cable pulled, Bluetooth dropped, device powered off)."""


class Transport(ABC):
    """Open on construction; ``read``, ``write``, ``close``; a context manager."""

    port: str

    @abstractmethod
    def read(self, timeout: float) -> bytes:
        """Bytes received, waiting at most ``timeout`` s for the first; b"" if none."""

    @abstractmethod
    def write(self, data: bytes) -> None:
        """Send all of ``data``."""

    @abstractmethod
    def close(self) -> None:
        ...

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class StreamTransport(Transport):
    """A byte stream read in batches: while data flows, each read first lets
    :data:`COALESCE_S` of it gather, so a fast stream wakes the reader once per batch
    rather than once per frame.  A subclass reads what is there in ``_read_available``."""

    _streaming = False

    def read(self, timeout: float) -> bytes:
        if self._streaming:  # data was flowing: let more gather, wake up once per batch
            time.sleep(min(COALESCE_S, timeout))
        data = self._read_available(timeout)
        self._streaming = bool(data)
        return data

    @abstractmethod
    def _read_available(self, timeout: float) -> bytes:
        """What the port holds, waiting at most ``timeout`` s for the first byte."""


class SerialTransport(StreamTransport):
    """A serial port or any pyserial URL (``socket://``, ``rfc2217://``, ``loop://``)."""

    def __init__(self, port: str, baud: int = 115200) -> None:
        self.port = port
        # two programs reading one port each get half of its bytes: lock it (flock on POSIX;
        # Windows opens COM ports exclusively by itself)
        import serial  # here, not at the top: a TCP or CAN port needs no pyserial

        self._serial = serial
        _check_is_device(port)
        exclusive = {"exclusive": True} if os.name == "posix" and "://" not in port else {}
        try:
            self.ser = serial.serial_for_url(port, baudrate=baud, timeout=0.1, write_timeout=2.0,
                                             **exclusive)
        except (serial.SerialException, OSError, ValueError) as e:
            raise UserError(_open_error(port, e)) from None
        if exclusive:
            _exclusive_tty(self.ser)
        self._timeout = 0.1

    def _read_available(self, timeout: float) -> bytes:
        try:
            n = self.ser.in_waiting
            if n:
                return self.ser.read(n)
            if timeout != self._timeout:
                self.ser.timeout = self._timeout = timeout
            data = self.ser.read(1)  # blocks in select until a byte or the timeout
            if data:  # the first byte of a batch: let the rest of it arrive
                time.sleep(min(COALESCE_S, timeout))
                n = self.ser.in_waiting
                if n:
                    data += self.ser.read(n)
            return data
        except (self._serial.SerialException, OSError) as e:
            raise Disconnected(f"{self.port}: {e}") from None

    def write(self, data: bytes) -> None:
        try:
            self.ser.write(data)
        except (self._serial.SerialException, OSError) as e:
            raise Disconnected(f"{self.port}: {e}") from None

    def close(self) -> None:
        try:
            self.ser.close()
        except (self._serial.SerialException, OSError):
            pass


class SocketTransport(StreamTransport):
    """A TCP byte stream, ``socket://host:port`` (a serial-to-WiFi bridge, ``twr sim --tcp``).

    pyserial's own ``socket://`` handler reports ``in_waiting`` as 0 or 1 (readable or
    not), so a reader that trusts it takes one byte per wake-up and falls behind the
    stream; this one waits in ``select`` and takes whatever the socket holds."""

    def __init__(self, port: str, baud: int = 115200) -> None:
        self.port = port
        u = urlsplit(port)
        try:
            host, tcp_port = u.hostname, u.port
        except ValueError:
            host = tcp_port = None
        if not host or tcp_port is None:
            raise UserError(f"{port}: a TCP port is socket://HOST:PORT, e.g. socket://127.0.0.1:5760")
        try:
            self.sock = socket.create_connection((host, tcp_port), timeout=TCP_CONNECT_TIMEOUT_S)
        except OSError as e:
            raise UserError(_open_error(port, e)) from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)

    def _recv(self) -> bytes:
        try:
            data = self.sock.recv(READ_MAX)
        except BlockingIOError:
            return b""
        except OSError as e:
            raise Disconnected(f"{self.port}: {e}") from None
        if not data:
            raise Disconnected(f"{self.port}: the other end closed the connection")
        return data

    def _read_available(self, timeout: float) -> bytes:
        try:
            ready, _, _ = select.select([self.sock], [], [], timeout)
        except (OSError, ValueError) as e:
            raise Disconnected(f"{self.port}: {e}") from None
        return self._recv() if ready else b""

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        deadline = time.monotonic() + 2.0
        while view:
            try:
                view = view[self.sock.send(view):]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise Disconnected(f"{self.port}: the other end takes no data") from None
                select.select([], [self.sock], [], 0.05)
            except OSError as e:
                raise Disconnected(f"{self.port}: {e}") from None

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass


class CanTransport(Transport):
    """The byte stream over a CAN bus through python-can: ``can:<interface>:<channel>``."""

    def __init__(self, port: str, baud: int = 115200, bitrate: int = CAN_DEFAULT_BITRATE) -> None:
        import can
        import serial  # python-can's slcan interface runs on pyserial

        self.port = port
        self._can = can
        self._errors = (can.CanError, OSError, serial.SerialException)
        _, interface, channel = (port.split(":", 2) + ["", ""])[:3]
        if not interface or not channel:
            raise UserError(f"{port}: a CAN port is can:<interface>:<channel>, "
                            "e.g. can:slcan:/dev/ttyACM0 or can:socketcan:can0")
        kwargs = {"bitrate": bitrate}
        if interface == "slcan":
            kwargs.update(tty_baudrate=baud, sleep_after_open=0.05)
        elif interface == "virtual":
            kwargs = {}
        try:
            self.bus = can.Bus(interface=interface, channel=channel, **kwargs)
        except (can.CanError, OSError, ValueError, ImportError) as e:
            raise UserError(_open_error(port, e)) from None

    def read(self, timeout: float) -> bytes:
        out = bytearray()
        try:
            msg = self.bus.recv(timeout)
            n = 0
            while msg is not None:
                if msg.arbitration_id == CAN_ID_FROM_DEVICE and not msg.is_remote_frame:
                    out += msg.data
                n += 1
                if n >= CAN_DRAIN_MAX:
                    break
                msg = self.bus.recv(0)
        except self._errors as e:
            raise Disconnected(f"{self.port}: {e}") from None
        return bytes(out)

    def write(self, data: bytes) -> None:
        try:
            for i in range(0, len(data), 8):
                self.bus.send(self._can.Message(arbitration_id=CAN_ID_TO_DEVICE,
                                                data=data[i:i + 8], is_extended_id=False))
        except self._errors as e:
            raise Disconnected(f"{self.port}: {e}") from None

    def close(self) -> None:
        try:
            self.bus.shutdown()
        except self._errors:
            pass


# scheme -> Transport class; packages add schemes through the entry-point group
# "twr.transports" (twr.sim_devices registers "sim"), as python-can's interfaces do
TRANSPORTS: dict[str, type[Transport]] = {"socket": SocketTransport, "can": CanTransport}
ENTRY_POINT_GROUP = "twr.transports"
_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]+):")  # two letters at least: not "C:"


def register_transport(scheme: str, cls: type[Transport]) -> None:
    """Make ``scheme:…`` port strings open ``cls(port, baud)``."""
    TRANSPORTS[scheme] = cls


def _from_entry_points(scheme: str) -> type[Transport] | None:
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == scheme:
            cls = ep.load()
            TRANSPORTS[scheme] = cls
            return cls
    return None


def transport_class(port: str) -> type[Transport]:
    """The class a port string names: its scheme's (registered here or by an installed
    package's entry point), else :class:`SerialTransport` (device paths and pyserial URLs)."""
    m = _SCHEME.match(port)
    if m:
        scheme = m.group(1).lower()
        cls = TRANSPORTS.get(scheme) or _from_entry_points(scheme)
        if cls is not None:
            return cls
    return SerialTransport


def open_transport(port: str, baud: int = 115200) -> Transport:
    """Open the transport a port string names (see the module docstring)."""
    return transport_class(port)(port, baud)


def _check_is_device(port: str) -> None:
    """A regular file or a folder named as a port gets one line, not pyserial's
    "Inappropriate ioctl for device"."""
    if "://" in port or not os.path.exists(port):
        return
    if os.path.isdir(port):
        raise UserError(f"{port} is a folder, not a serial port; `twr ports` lists the serial ports found")
    if os.path.isfile(port):
        raise UserError(f"{port} is a regular file, not a serial port (to read a capture, "
                        "`twr decode FILE`); `twr ports` lists the serial ports found")


def _exclusive_tty(ser) -> None:
    """TIOCEXCL: the kernel refuses any later open of the tty (EBUSY), so a plain
    ``serial.Serial`` or ``cat`` beside the logger cannot steal its bytes; the flock that
    pyserial's ``exclusive`` takes only stops programs that ask for it.  (A process with
    CAP_SYS_ADMIN, root, is still let in: the kernel's rule.)"""
    try:
        import fcntl
        import termios

        fcntl.ioctl(ser.fileno(), termios.TIOCEXCL)
    except (ImportError, AttributeError, OSError, ValueError):
        pass  # not a tty (a pyserial URL) or not POSIX: the flock is what there is


def has_baud(port: str) -> bool:
    """Whether a baud rate means anything on ``port``: serial ports and SLCAN adapters,
    not TCP, virtual CAN buses or in-process virtual devices."""
    m = _SCHEME.match(port)
    if not m:
        return True
    scheme = m.group(1).lower()
    if scheme == "can":
        return port.split(":")[1:2] == ["slcan"]
    return scheme not in ("socket", "sim")


def _open_error(port: str, e: BaseException) -> str:
    err = getattr(e, "errno", None)
    text = str(e)
    if err == errno.ENOENT or "No such file" in text:
        return f"cannot open {port}: no such port; `twr ports` lists the serial ports found"
    if err in (errno.EACCES, errno.EPERM) or "Permission denied" in text:
        return (f"cannot open {port}: permission denied; add yourself to the port's group "
                "(`sudo usermod -aG dialout $USER`, then log in again)")
    if err == errno.EBUSY or "busy" in text.lower() or "exclusively lock" in text:
        pid = lock_holder(port)
        return (f"cannot open {port}: {port} is in use by another program"
                f"{f' (pid {pid})' if pid else ''}; close that program or use another port")
    if "Connection refused" in text:
        return f"cannot open {port}: connection refused; is the device (or `twr sim --tcp`) running?"
    return f"cannot open {port}: {text.splitlines()[0] if text else type(e).__name__}"


def lock_holder(port: str) -> int | None:
    """The pid holding a POSIX lock on ``port``, from /proc/locks (Linux), or None."""
    try:
        st = os.stat(port)
        with open("/proc/locks") as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    want = (os.major(st.st_dev), os.minor(st.st_dev), st.st_ino)
    for line in lines:
        parts = line.split()
        try:  # "1: FLOCK  ADVISORY  WRITE 12345 00:19:5 0 EOF" (major:minor hex, inode decimal)
            pid, dev = int(parts[4]), parts[5].split(":")
            if (int(dev[0], 16), int(dev[1], 16), int(dev[2])) == want and pid != os.getpid():
                return pid
        except (IndexError, ValueError):
            continue
    return None
