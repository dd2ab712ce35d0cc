"""The boards' ROM bootloaders, simulated where their protocols are open, so ``twr flash``
is tested against the real programmers on a pseudo-terminal:

* :class:`An3155` — the STM32F407's system-memory bootloader on USART1 (ST AN3155: 0x7F
  to start, Get, Get Version, Get ID, Read Memory, Go, Write Memory, Extended Erase,
  Write/Readout Unprotect), which ``stm32flash`` speaks; the flash as RM0090's sectors.
* :class:`SamBa` — the SAM3X8E's SAM-BA monitor on the Due's programming port, as ``bossac``
  drives it: ``N#`` ``V#``, ``w``/``W`` words, ``S``/``R`` blocks by XMODEM-CRC, ``G`` (bossac's
  word-copy applet, or the image), the EEFC's commands (erase all, write page, GPNVM bits)
  and the reset controller.

Each takes the bytes the PC sent and returns what the board answers; ``started`` is the
address the board runs after Go or reset (None while in the bootloader) and ``image()`` the
flash from its base.  Memory nobody wrote reads as erased flash or zeros.
"""

from __future__ import annotations

import struct
from abc import ABC, abstractmethod
from typing import Generator

ACK, NACK = 0x79, 0x1F


class _Protocol(ABC):
    """A byte protocol as a generator: it yields how many bytes it needs next and is sent
    them; what it answers goes to ``out``."""

    def __init__(self) -> None:
        self.out = bytearray()
        self.started: int | None = None
        self._buf = bytearray()
        self._gen = self._run()
        self._need = next(self._gen)

    @abstractmethod
    def _run(self) -> Generator[int, bytes, None]:
        """The protocol: ``chunk = yield n`` for each next n bytes."""

    def feed(self, data: bytes) -> bytes:
        self._buf += data
        while self.started is None and len(self._buf) >= self._need:
            chunk = bytes(self._buf[:self._need])
            del self._buf[:self._need]
            try:
                self._need = self._gen.send(chunk)
            except StopIteration:  # it ran the image: the bootloader is gone
                break
        out, self.out = bytes(self.out), bytearray()
        return out


# ---------------------------------------------------------------- STM32F407, AN3155

STM32_FLASH = 0x08000000
STM32_SECTORS = [16 << 10] * 4 + [64 << 10] + [128 << 10] * 7  # RM0090 table 5: 1 MB


class An3155(_Protocol):
    VERSION = 0x31
    PID = 0x0413  # STM32F405/407
    COMMANDS = (0x00, 0x01, 0x02, 0x11, 0x21, 0x31, 0x44, 0x63, 0x73, 0x82, 0x92)

    def __init__(self) -> None:
        self.flash = bytearray(b"\xff" * sum(STM32_SECTORS))
        self.ram = bytearray(128 << 10)
        self.erases: list[int] = []  # the sectors erased, in order
        super().__init__()

    def image(self) -> bytes:
        return bytes(self.flash)

    def _mem(self, addr: int, n: int) -> tuple[bytearray, int] | None:
        for base, mem in ((STM32_FLASH, self.flash), (0x20000000, self.ram)):
            if base <= addr and addr + n <= base + len(mem):
                return mem, addr - base
        return None

    @staticmethod
    def _xor(data: bytes) -> int:
        x = 0
        for b in data:
            x ^= b
        return x

    def _address(self, raw: bytes) -> int | None:
        return struct.unpack(">I", raw[:4])[0] if self._xor(raw[:4]) == raw[4] else None

    def _erase(self, sector: int) -> None:
        start = sum(STM32_SECTORS[:sector])
        self.flash[start:start + STM32_SECTORS[sector]] = b"\xff" * STM32_SECTORS[sector]
        self.erases.append(sector)

    def _write_memory(self):
        addr = self._address((yield 5))
        if addr is None:
            self.out.append(NACK)
            return
        self.out.append(ACK)
        (n1,) = yield 1
        body = yield n1 + 2
        data, check = body[:-1], body[-1]
        where = self._mem(addr, len(data))
        if self._xor(bytes((n1,)) + data) != check or where is None:
            self.out.append(NACK)
            return
        mem, at = where
        if mem is self.flash and any(b != 0xFF for b in mem[at:at + len(data)]):
            self.out.append(NACK)  # programming what is not erased: the chip's PGSERR
            return
        mem[at:at + len(data)] = data
        self.out.append(ACK)

    def _extended_erase(self):
        head = yield 2
        n = struct.unpack(">H", head)[0]
        if n >= 0xFFF0:  # mass erase (0xFFFF), bank 1 (0xFFFE), bank 2 (0xFFFD)
            (check,) = yield 1
            if check != self._xor(head):
                self.out.append(NACK)
                return
            for k in range(len(STM32_SECTORS)):
                self._erase(k)
        else:
            body = yield 2 * (n + 1) + 1
            sectors = struct.unpack(f">{n + 1}H", body[:-1])
            if self._xor(head + body[:-1]) != body[-1] or max(sectors) >= len(STM32_SECTORS):
                self.out.append(NACK)
                return
            for k in sectors:
                self._erase(k)
        self.out.append(ACK)

    def _run(self):
        while (yield 1) != b"\x7f":  # autobaud: anything before 0x7F is line noise
            pass
        self.out.append(ACK)
        while True:
            cmd, comp = yield 2
            if cmd ^ comp != 0xFF or cmd not in self.COMMANDS:
                self.out.append(NACK)
                continue
            self.out.append(ACK)
            if cmd == 0x00:  # Get
                self.out += bytes((len(self.COMMANDS), self.VERSION, *self.COMMANDS, ACK))
            elif cmd == 0x01:  # Get Version & Read Protection Status
                self.out += bytes((self.VERSION, 0, 0, ACK))
            elif cmd == 0x02:  # Get ID
                self.out += bytes((1, self.PID >> 8, self.PID & 0xFF, ACK))
            elif cmd == 0x11:  # Read Memory
                addr = self._address((yield 5))
                if addr is None:
                    self.out.append(NACK)
                    continue
                self.out.append(ACK)
                n1, c = yield 2
                where = self._mem(addr, n1 + 1)
                if n1 ^ c != 0xFF:
                    self.out.append(NACK)
                    continue
                self.out.append(ACK)
                self.out += where[0][where[1]:where[1] + n1 + 1] if where else bytes(n1 + 1)
            elif cmd == 0x21:  # Go
                addr = self._address((yield 5))
                self.out.append(ACK if addr is not None else NACK)
                if addr is not None:
                    self.started = addr
                    return
            elif cmd == 0x31:  # Write Memory
                yield from self._write_memory()
            elif cmd == 0x44:  # Extended Erase
                yield from self._extended_erase()
            elif cmd in (0x63, 0x73, 0x82, 0x92):  # (un)protect: done, and the chip resets
                if cmd == 0x63:
                    (n1,) = yield 1
                    yield n1 + 2
                self.out.append(ACK)
                if cmd == 0x92:
                    for k in range(len(STM32_SECTORS)):
                        self._erase(k)
                self.started = STM32_FLASH  # the system reset: out of the bootloader
                return


# ---------------------------------------------------------------- SAM3X8E, SAM-BA

SAM_FLASH, SAM_PAGE, SAM_PAGES = 0x00080000, 256, 2048   # two planes of 1024 pages
SAM_SRAM = 0x20000000
SAM_CHIPID = 0x285E0A60  # SAM3X8E (CHIPID_CIDR)
EEFC = {0x400E0A00: 0, 0x400E0C00: 1}
RSTC_CR = 0x400E1A00
SOH, EOT, XACK, XNAK, CRC_START = 0x01, 0x04, 0x06, 0x15, 0x43


def _crc16(data: bytes) -> int:
    crc = 0
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


class SamBa(_Protocol):
    VERSION = b"v1.1 Dec 15 2010 19:25:04\n\r"

    def __init__(self) -> None:
        self.flash = bytearray(b"\xff" * (SAM_PAGE * SAM_PAGES))
        self.latch = bytearray(b"\xff" * SAM_PAGE)
        self.sram = bytearray(96 << 10)
        self.gpnvm = 0
        self.frr: list[int] = []
        self.commands: list[tuple[int, int, int]] = []  # (plane, command, argument) of each FCR write
        super().__init__()

    def image(self) -> bytes:
        return bytes(self.flash)

    # ---- memory
    def read(self, addr: int, n: int) -> bytes:
        if SAM_FLASH <= addr < SAM_FLASH + len(self.flash):
            return bytes(self.flash[addr - SAM_FLASH:addr - SAM_FLASH + n])
        if SAM_SRAM <= addr < SAM_SRAM + len(self.sram):
            return bytes(self.sram[addr - SAM_SRAM:addr - SAM_SRAM + n])
        if n == 4:
            return struct.pack("<I", self._register(addr))
        return bytes(n)

    def _register(self, addr: int) -> int:
        if addr == 0x400E0940:
            return SAM_CHIPID
        if addr == 0xE000ED00:
            return 0x412FC230  # Cortex-M3 r2p0
        if addr == 0:
            return 0x20001000  # the ROM's vector table: its stack pointer
        if addr - 0x08 in EEFC:
            return 1  # FSR: FRDY
        if addr - 0x0C in EEFC:
            return self.frr.pop(0) if self.frr else 0
        return 0

    def write(self, addr: int, data: bytes) -> None:
        if SAM_FLASH <= addr < SAM_FLASH + len(self.flash):  # the flash's latch buffer
            at = (addr - SAM_FLASH) % SAM_PAGE
            self.latch[at:at + len(data)] = data
        elif SAM_SRAM <= addr < SAM_SRAM + len(self.sram):
            self.sram[addr - SAM_SRAM:addr - SAM_SRAM + len(data)] = data
        elif len(data) == 4:
            self._register_write(addr, struct.unpack("<I", data)[0])

    def _register_write(self, addr: int, value: int) -> None:
        if addr - 0x04 in EEFC and value >> 24 == 0x5A:
            plane, cmd, arg = EEFC[addr - 0x04], value & 0xFF, (value >> 8) & 0xFFFF
            self.commands.append((plane, cmd, arg))
            page = plane * (SAM_PAGES // 2) + arg
            if cmd in (0x01, 0x03) and page < SAM_PAGES:  # WP, EWP: the latch into the page
                at = page * SAM_PAGE
                old = self.flash[at:at + SAM_PAGE] if cmd == 0x01 else b"\xff" * SAM_PAGE
                self.flash[at:at + SAM_PAGE] = bytes(a & b for a, b in zip(old, self.latch))
                self.latch = bytearray(b"\xff" * SAM_PAGE)
            elif cmd == 0x05:  # EA: the plane erased
                half = len(self.flash) // 2
                self.flash[plane * half:(plane + 1) * half] = b"\xff" * half
            elif cmd == 0x0B:
                self.gpnvm |= 1 << arg
            elif cmd == 0x0C:
                self.gpnvm &= ~(1 << arg)
            elif cmd == 0x0D:
                self.frr = [self.gpnvm]
            elif cmd == 0x0A:
                self.frr = [0]  # no region locked
        elif addr == RSTC_CR and value >> 24 == 0xA5 and value & 1:  # PROCRST
            self.started = SAM_FLASH if self.gpnvm & 2 else 0  # GPNVM1: boot from flash

    def _go(self, addr: int) -> None:
        """G: bossac's word-copy applet (its reset vector at addr: dst, src and words after
        it), which copies words from SRAM to the flash's latch or from flash to SRAM."""
        dst, src, words = struct.unpack("<III", self.read(addr + 8, 12))
        self.write(dst, self.read(src, 4 * words))

    # ---- the monitor
    def _line(self):
        text = bytearray()
        while True:
            (b,) = yield 1
            if b == ord("#"):
                return bytes(text)
            if b in (0x80, 0x0A, 0x0D) and not text:  # the auto-baud bytes, stray line ends
                continue
            text.append(b)

    def _xmodem_receive(self, n: int):
        data = bytearray()
        self.out.append(CRC_START)
        block = 1
        while True:
            (head,) = yield 1
            if head == EOT:
                self.out.append(XACK)
                return bytes(data[:n])
            rest = yield 132  # number, its complement, 128 bytes, CRC
            payload, crc = rest[2:130], struct.unpack(">H", rest[130:132])[0]
            if head != SOH or rest[0] != block & 0xFF or rest[0] ^ rest[1] != 0xFF or _crc16(payload) != crc:
                self.out.append(XNAK)
                continue
            data += payload
            block += 1
            self.out.append(XACK)

    def _xmodem_send(self, data: bytes):
        while (yield 1) != bytes((CRC_START,)):  # the receiver starts it
            pass
        for k in range(0, len(data), 128):
            payload = data[k:k + 128].ljust(128, b"\0")
            number = (k // 128 + 1) & 0xFF
            self.out += bytes((SOH, number, 0xFF ^ number)) + payload + struct.pack(">H", _crc16(payload))
            (answer,) = yield 1
            if answer != XACK:
                return
        self.out.append(EOT)
        yield 1  # its ACK

    def _run(self):
        while True:
            line = (yield from self._line()).decode("ascii", "replace")
            try:
                cmd, args = line[:1], [int(a, 16) for a in line[1:].split(",") if a.strip()]
            except ValueError:  # line noise (another program's bytes): the monitor ignores it
                continue
            if cmd == "":
                self.out += b"\n\r>"
            elif cmd == "N":
                self.out += b"\n\r"
            elif cmd == "T":
                self.out += b"\n\r>"
            elif cmd == "V":
                self.out += self.VERSION
            elif cmd in "wo" and args:
                n = 4 if cmd == "w" else 1
                self.out += self.read(args[0], n)
            elif cmd in "WO" and len(args) == 2:
                self.write(args[0], struct.pack("<I", args[1]) if cmd == "W" else bytes((args[1] & 0xFF,)))
            elif cmd == "S" and len(args) == 2:
                self.write(args[0], (yield from self._xmodem_receive(args[1])))
            elif cmd == "R" and len(args) == 2:
                yield from self._xmodem_send(self.read(args[0], args[1]))
            elif cmd == "G" and args:
                if SAM_SRAM <= args[0] < SAM_SRAM + len(self.sram):
                    self._go(args[0])
                else:
                    self.started = args[0]
            if self.started is not None:
                return
