"""Serial ports and the HC-05 Bluetooth module: the ports found (Bluetooth ones marked)
and a line-oriented AT client for the module's set-up mode."""

from __future__ import annotations

import re
import time

from twr.common.errors import UserError

from .transport import Disconnected, SerialTransport

AT_BAUD = 38400          # HC-05 AT mode (KEY pin high at power-on)
AT_TIMEOUT_S = 1.0
BT_HINTS = ("bluetooth", "bthenum", "rfcomm")


def list_ports() -> list[dict]:
    from serial.tools import list_ports as lp

    out = []
    for p in sorted(lp.comports(), key=lambda p: p.device):
        text = f"{p.device} {p.description} {p.hwid}".lower()
        out.append({"port": p.device, "description": p.description, "hwid": p.hwid,
                    "bluetooth": any(h in text for h in BT_HINTS)})
    return out


class AtPort:
    """Line-oriented AT exchange with an HC-05: command + CR LF, replies end in OK or ERROR."""

    def __init__(self, port: str, baud: int) -> None:
        self.port, self.baud = port, baud
        self.t = SerialTransport(port, baud)

    def ask(self, cmd: str, timeout: float = AT_TIMEOUT_S) -> list[str]:
        self.t.write(cmd.encode("ascii") + b"\r\n")
        buf = b""
        deadline = time.monotonic() + timeout
        try:
            while time.monotonic() < deadline:
                buf += self.t.read(0.05)
                lines = buf.decode("ascii", "replace").split("\r\n")
                done = [x for x in lines[:-1] if x == "OK" or x.startswith("ERROR")]
                if done:
                    return [x for x in lines[:-1] if x]
        except Disconnected as e:
            raise UserError(f"{self.port} went away during the AT session ({e})") from None
        return [x for x in buf.decode("ascii", "replace").split("\r\n") if x] or []

    def must(self, cmd: str) -> list[str]:
        reply = self.ask(cmd)
        if not reply or reply[-1] != "OK":
            raise UserError(f"{cmd} was answered {' / '.join(reply) or 'with nothing'}; "
                            f"{hc05_error_hint(reply)}")
        return reply[:-1]

    def close(self) -> None:
        self.t.close()


def hc05_error_hint(reply: list[str]) -> str:
    codes = {"3": "the name is too long (32 characters at most)",
             "4": "the name is empty", "F": "the PIN is empty", "10": "the PIN is too long",
             "12": "that baud rate is not one the module supports (4800 … 1382400)",
             "0": "the module does not know this command (an HC-06 or another firmware?)"}
    m = re.match(r"ERROR:\((\w+)\)", reply[-1]) if reply else None
    return codes.get(m.group(1).upper(), f"module error {m.group(1)}") if m else \
        "the module did not answer; is it still in AT mode?"


AT_BAUDS = (38400, 9600, 115200, 57600, 19200, 4800, 230400)  # what a module may answer at


def answering_baud(port: str, tried: int) -> int | None:
    """The first rate of AT_BAUDS other than ``tried`` at which the module answers ``AT``."""
    for baud in AT_BAUDS:
        if baud == tried:
            continue
        try:
            at = AtPort(port, baud)
        except UserError:
            return None
        try:
            if at.ask("AT", timeout=0.3)[-1:] == ["OK"]:
                return baud
        finally:
            at.close()
    return None
