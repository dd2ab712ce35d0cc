"""The STM32F407 image on an emulated STM32F4: QEMU's Netduino Plus 2 (an STM32F405, the
same Cortex-M4F and USART), its USART1 on a local TCP socket that this process holds and
relays to the PC's port (:func:`relay`), as a USB-serial bridge relays a real board's.

QEMU runs with ``-icount``: each instruction takes ``2**ICOUNT_SHIFT`` ns of device time and,
while the firmware waits for its next interrupt, device time follows the host clock, so
the firmware's SysTick, its watchdog and its stream rates run in real time while the CPU
work it does per tick is counted in instructions.
"""

from __future__ import annotations

import select
import shutil
import socket
import subprocess
import time
from pathlib import Path

from twr.common.errors import UserError

MACHINE = "netduinoplus2"
IMAGES = {"twip": "twr-twip.elf", "motor-rig": "twr-rig.elf"}
ICOUNT_SHIFT = 2       # 4 ns per instruction: a 168 MHz core at about 1.5 cycles each
BOOT_TIMEOUT_S = 10.0  # QEMU's socket listening, from its start
STOP_TIMEOUT_S = 2.0   # QEMU's exit after SIGTERM, then SIGKILL
INSTALL = "apt-get install qemu-system-arm (Debian's QEMU emulates the STM32F4 as -M netduinoplus2)"
BUILD = ("make -C firmware stm32f407 in a twr checkout (needs Debian's gcc-arm-none-eabi and "
         "libnewlib-arm-none-eabi)")


def find_image(kind: str, image: Path | None = None) -> Path:
    """The STM32 image for ``kind``: ``image`` if given, else the checkout's build (the one
    this package was installed from, then the working directory's)."""
    if kind not in IMAGES:
        raise UserError(f"--qemu runs the STM32F407 images ({', '.join(IMAGES)}); {kind} runs on the "
                        "Due, or only as a virtual device: drop --qemu")
    if image is not None:
        if not image.is_file():
            raise UserError(f"--image {image}: no such file; build it with {BUILD}")
        return image
    roots = [Path(__file__).resolve().parents[1], Path.cwd()]
    for root in roots:
        path = root / "firmware" / "build" / "stm32f407" / IMAGES[kind]
        if path.is_file():
            return path
    raise UserError(f"no {IMAGES[kind]} to boot: build it with {BUILD}, or give --image PATH")


def qemu_binary() -> str:
    path = shutil.which("qemu-system-arm")
    if path is None:
        raise UserError(f"--qemu needs qemu-system-arm, which is not on PATH: {INSTALL}")
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuBoard:
    """QEMU booting ``image``; ``read``/``write`` are its USART1's bytes.  QEMU waits for
    this process's connection before the core starts, so no byte of the boot is lost."""

    def __init__(self, image: Path) -> None:
        port = _free_port()
        self.command = [qemu_binary(), "-M", MACHINE, "-nographic", "-monitor", "none",
                        "-serial", f"tcp:127.0.0.1:{port},server=on,wait=on,nodelay=on", "-kernel", str(image)]
        self.proc = subprocess.Popen(self.command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE)
        self.sock = self._connect(port)

    def _connect(self, port: int) -> socket.socket:
        deadline = time.monotonic() + BOOT_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                err = self.proc.stderr.read().decode(errors="replace").strip().splitlines()
                raise UserError(f"qemu-system-arm exited ({self.proc.returncode}): "
                                f"{err[-1] if err else 'no message'}")
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=0.2)
            except OSError:
                time.sleep(0.02)
                continue
            sock.setblocking(False)
            return sock
        self.close()
        raise UserError(f"qemu-system-arm did not open its USART's socket within {BOOT_TIMEOUT_S:g} s")

    def read(self, timeout: float) -> bytes:
        """The board's bytes within ``timeout`` [s] (b"" when none came)."""
        ready, _, _ = select.select([self.sock], [], [], timeout)
        if not ready:
            return b""
        try:
            data = self.sock.recv(65536)
        except BlockingIOError:
            return b""
        if not data:
            raise OSError("QEMU closed the board's USART")
        return data

    def write(self, data: bytes) -> None:
        self.sock.setblocking(True)
        try:
            self.sock.sendall(data)
        finally:
            self.sock.setblocking(False)

    def close(self) -> None:
        try:
            self.sock.close()
        except (AttributeError, OSError):
            pass
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(STOP_TIMEOUT_S)
        if self.proc.stderr is not None:
            self.proc.stderr.close()


def relay(board: QemuBoard, endpoint, stopped, duration_s: float | None = None) -> dict:
    """Bytes both ways between the board's USART and the PC's ``endpoint`` until
    ``stopped()`` or ``duration_s`` of host time; the bytes counted each way."""
    sent = received = lost = 0
    end = None if duration_s is None else time.monotonic() + duration_s
    while not stopped() and (end is None or time.monotonic() < end):
        data = board.read(0.002)
        if data:
            lost += endpoint.send(data, block=False)
            sent += len(data)
        incoming = endpoint.poll(0)
        if incoming:
            board.write(incoming)
            received += len(incoming)
    return {"bytes_from_board": sent, "bytes_to_board": received, "bytes_lost_on_wire": lost}
