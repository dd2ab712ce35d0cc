"""The STM32F407 image booted in QEMU's emulated STM32F4 (`twr sim twip --qemu`), driven
through its USART1 by the toolkit's own commands, as a lab drives the board."""

import shutil
import subprocess
import time

import pytest
import serial
from conftest import ROOT, mcap_messages, run_twr, start_sim, stop_sim

from twr import link


@pytest.fixture(scope="module")
def twip_image(tmp_path_factory):
    """The pendulum's image, built here with warnings as errors.  Skips only where apt is
    absent; where it is there, .ci/run has installed the toolchain and QEMU."""
    missing = [t for t in ("arm-none-eabi-gcc", "make", "qemu-system-arm") if shutil.which(t) is None]
    if missing and shutil.which("apt-get") is None:
        pytest.skip(f"{', '.join(missing)} absent and no apt-get to install them from")
    assert not missing, (f"{', '.join(missing)} absent: apt-get install gcc-arm-none-eabi "
                         "libnewlib-arm-none-eabi qemu-system-arm make (.ci/run does, as root)")
    build = tmp_path_factory.mktemp("firmware")
    elf = build / "stm32f407" / "twr-twip.elf"
    r = subprocess.run(["make", "-C", str(ROOT / "firmware"), f"BUILD={build}", str(elf)],
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    return elf


def _device_rate(records) -> float:
    """Frames per second of device time (the frames' t_us), first to last."""
    t = [body["t_us"] for _, _, body in records]
    return (len(t) - 1) / ((t[-1] - t[0]) / 1e6)


def test_the_stm32_image_boots_in_qemu_and_the_toolkit_drives_it(twip_image, tmp_path):
    proc, port = start_sim("twip", "--qemu", "--image", twip_image)
    try:
        assert port.startswith("socket://127.0.0.1:")
        r = run_twr("info", port, timeout=60)
        assert r.returncode == 0, r.stderr
        assert "board stm32f407" in r.stdout and "firmware twr-" in r.stdout, r.stdout

        out = tmp_path / "qemu.mcap"
        r = run_twr("log", port, "--out", out, "--duration", "10", timeout=60)
        assert r.returncode == 0, r.stderr
        ch = mcap_messages(out)
        stats = ch["/link/stats"][-1][2]
        assert stats["crc_errors"] == stats["framing_errors"] == stats["lost"] == 0, stats
        assert stats["pongs_received"] == stats["pings_sent"] >= 40, stats
        # every stream at the rate the image sets at boot, judged in device time
        for name, hz in (("imu_raw", 100), ("attitude", 20), ("twip_state", 20), ("motor", 20),
                         ("system", 10), ("heartbeat", 1)):
            rate = _device_rate(ch[f"/twip/{name}"])
            assert abs(rate - hz) < 0.03 * hz, (name, rate)
        assert {b["board"] for _, _, b in ch["/twip/hello"]} == {"stm32f407"}

        # the 500 ms watchdog: commands stop, the robot stops; set_mode run brings it back
        with serial.serial_for_url(port, timeout=0.05) as s:
            dec = link.Decoder()

            def read_until(pred, seconds, ping=False):
                end, next_ping = time.monotonic() + seconds, 0.0
                while time.monotonic() < end:
                    if ping and time.monotonic() >= next_ping:
                        s.write(link.encode("ping", {"nonce": 7, "pc_t_us": 0}))
                        next_ping = time.monotonic() + 0.1
                    for m in dec.feed(s.read(4096)):
                        if pred(m):
                            return m
                return None

            s.write(link.encode("set_mode", {"mode": "run"}))
            ack = read_until(lambda m: m.name == "ack" and m.fields["cmd_id"] == 0x41, 3, ping=True)
            assert ack is not None and ack.fields["status"] == "ok"
            beat = read_until(lambda m: m.name == "heartbeat", 3, ping=True)
            assert beat.fields["state"] == "running"
            tripped = read_until(lambda m: m.name == "heartbeat" and m.fields["state"] == "watchdog", 4)
            assert tripped is not None, "no watchdog state within 4 s of the last command"
            s.write(link.encode("set_mode", {"mode": "run"}))
            ack = read_until(lambda m: m.name == "ack" and m.fields["cmd_id"] == 0x41, 3, ping=True)
            assert ack is not None and ack.fields["status"] == "ok"
            beat = read_until(lambda m: m.name == "heartbeat", 3, ping=True)
            assert beat.fields["state"] == "running"
    finally:
        err = stop_sim(proc)
    assert "on QEMU (twr-twip.elf) stopped" in err, err


def test_qemu_says_what_is_missing(tmp_path):
    r = run_twr("sim", "twip", "--qemu", "--image", tmp_path / "none.elf")
    assert r.returncode != 0 and "no such file" in r.stderr and "make -C firmware stm32f407" in r.stderr
    assert r.stderr.count("\n") == 1, r.stderr
    r = run_twr("sim", "twmr", "--qemu")
    assert r.returncode != 0 and "drop --qemu" in r.stderr and r.stderr.count("\n") == 1
    r = run_twr("sim", "twip", "--qemu", "--hc05")
    assert r.returncode != 0 and "--hc05 is the virtual device's" in r.stderr
