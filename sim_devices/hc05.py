"""The HC-05 Bluetooth serial module in front of a device, sans I/O.

AT mode (the KEY pin high at power-on, 38400 baud) answers the module's command set
(HC-03/05 AT command set, rev. April 2011): each command ends with CR LF; replies are
``OK``, ``+NAME:…`` then ``OK`` for queries, or ``ERROR:(n)`` with the module's hex error
code.  ``AT+RESET`` restarts the module into data mode.  In data mode bytes pass through
in radio bursts every 10–30 ms, and "out of range" drop-outs lose what is sent meanwhile.
"""

from __future__ import annotations

import numpy as np

AT_BAUD = 38400
BAUDS = (4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600, 1382400)
DEFAULTS = {"name": "HC-05", "uart": (9600, 0, 0), "pswd": "1234", "role": 0}


class Hc05:
    def __init__(self, at_mode: bool = False, seed: int = 0, dropout_per_s: float = 0.0,
                 version: str = "2.0-20100601", addr: str = "98d3:31:fb1234") -> None:
        self.mode = "at" if at_mode else "data"
        self.version, self.addr = version, addr
        self.rng = np.random.default_rng(seed + 104729)
        self.dropout_per_s = dropout_per_s
        self.name, self.uart, self.pswd, self.role = (DEFAULTS["name"], DEFAULTS["uart"],
                                                      DEFAULTS["pswd"], DEFAULTS["role"])
        self._line = b""
        self._burst = bytearray()
        self._next_burst = 0.0
        self._dropout_until = -1.0
        self.bytes_lost = 0
        self.resets = 0

    @property
    def baud(self) -> int:
        return AT_BAUD if self.mode == "at" else self.uart[0]

    # ------------------------------------------------------------- PC side
    def from_pc(self, data: bytes) -> tuple[bytes, bytes]:
        """Bytes from the PC -> (bytes for the device, reply bytes for the PC)."""
        if self.mode == "data":
            return data, b""
        reply = bytearray()
        self._line += data
        while b"\r\n" in self._line:
            line, self._line = self._line.split(b"\r\n", 1)
            reply += self._at(line.decode("ascii", "replace"))
        return b"", bytes(reply)

    def _at(self, cmd: str) -> bytes:
        def ok(*lines: str) -> bytes:
            return "".join(f"{x}\r\n" for x in (*lines, "OK")).encode()

        def err(code: int) -> bytes:
            return f"ERROR:({code:X})\r\n".encode()

        up = cmd.upper()
        if up == "AT":
            return ok()
        if not up.startswith("AT+"):
            return err(0)
        key, _, arg = cmd[3:].partition("=")
        key = key.upper()
        query = key.endswith("?")
        key = key.rstrip("?")
        if key == "RESET" and not arg and not query:
            self.mode = "data"
            self.resets += 1
            return ok()
        if key == "ORGL" and not arg and not query:
            self.name, self.uart, self.pswd, self.role = (DEFAULTS["name"], DEFAULTS["uart"],
                                                          DEFAULTS["pswd"], DEFAULTS["role"])
            return ok()
        if key == "VERSION" and query:
            return ok(f"+VERSION:{self.version}")
        if key == "ADDR" and query:
            return ok(f"+ADDR:{self.addr}")
        if key == "NAME":
            if query:
                return ok(f"+NAME:{self.name}")
            if not arg:
                return err(4)
            if len(arg) > 32:
                return err(3)
            self.name = arg
            return ok()
        if key == "ROLE":
            if query:
                return ok(f"+ROLE:{self.role}")
            if arg not in ("0", "1", "2"):
                return err(0x11)
            self.role = int(arg)
            return ok()
        if key in ("PSWD", "PIN"):
            if query:
                return ok(f"+PSWD:{self.pswd}" if key == "PSWD" else f'+PIN:"{self.pswd}"')
            pin = arg.strip('"')
            if not pin:
                return err(0xF)
            if len(pin) > 16:
                return err(0x10)
            self.pswd = pin
            return ok()
        if key == "UART":
            if query:
                return ok("+UART:{},{},{}".format(*self.uart))
            parts = arg.split(",")
            if len(parts) != 3 or not all(p.isdigit() for p in parts):
                return err(0)
            baud, stop, parity = map(int, parts)
            if baud not in BAUDS:
                return err(0x12)
            if stop not in (0, 1):
                return err(0x13)
            if parity not in (0, 1, 2):
                return err(0x14)
            self.uart = (baud, stop, parity)
            return ok()
        return err(0)

    # ------------------------------------------------------------- device side
    def to_pc(self, data: bytes, now: float) -> bytes:
        """Device bytes -> what reaches the PC by ``now`` [s]: nothing in AT mode."""
        if self.mode == "at":
            return b""
        if self.dropout_per_s and now >= self._dropout_until and \
                self.rng.random() < self.dropout_per_s * 0.01:
            self._dropout_until = now + self.rng.uniform(0.5, 2.0)
        if now < self._dropout_until:
            self.bytes_lost += len(data)
            return b""
        self._burst += data
        if now < self._next_burst:
            return b""
        self._next_burst = now + self.rng.uniform(0.010, 0.030)
        out = bytes(self._burst)
        self._burst.clear()
        return out
