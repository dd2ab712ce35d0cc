"""#31: the firmware's MPU9250 driver, its fault state, the watchdog and the fault handler's
record, on the simulated board (the board's loop, its SPI and watchdog taking their real
time) and through the commands a lab runs."""

import numpy as np
import pytest
from conftest import run_twr

from twr import link
from twr.sim_devices.device import Device

# each fault of the board, the reason the robot gives on the wire, and its last reset
REASONS = {
    "imu": ("imu_not_found", "IMU not found (WHO_AM_I 0x00)", "power_on"),
    "imu-id": ("imu_not_found", "IMU not found (WHO_AM_I 0x12)", "power_on"),
    "imu-writes": ("imu_config", "IMU configuration lost (register 0x6A reads 0x00, written 0x10)", "power_on"),
    "imu-stuck": ("imu_stuck", "IMU reading stuck (the same counts for 50 ms)", "power_on"),
    "imu-zeros": ("imu_zeros", "IMU reads all zeros (for 50 ms)", "power_on"),
    "hard-fault": ("hard_fault", "hard fault at 0x08000C48 (CFSR 0x00010000, LR 0x08000B3B)", "hard_fault"),
    "stall": ("watchdog_reset", "the watchdog reset the board (its main loop stopped)", "watchdog"),
}


def _run(dev, seconds, commands=()):
    dec, msgs = link.Decoder(), []
    for k in range(int(seconds / 0.1)):
        if k == int(seconds / 0.1) - 5:
            for name, fields in commands:
                dev.receive(link.encode(name, fields, seq=k))
        msgs += dec.feed(b"".join(f for _, f in dev.advance(0.1)))
    return msgs


@pytest.mark.parametrize("fault", list(REASONS))
def test_each_fault_ends_in_the_fault_state_with_the_motors_off_and_its_reason_on_the_wire(fault):
    fault_id, _, cause = REASONS[fault]
    dev = Device("twip", seed=2, fault=fault, rates={"heartbeat": 10.0, "device_stats": 10.0, "motor": 20.0})
    msgs = _run(dev, 2.5, [("set_mode", {"mode": "run"}), ("set_duty", {"duty_left": 0.5, "duty_right": 0.5}),
                           ("set_stream_rate", {"msg_id": 0x03, "rate_hz": 5.0})])
    by = {}
    for m in msgs:
        by.setdefault(m.name, []).append(m.fields)
    assert by["heartbeat"][-1]["state"] == "fault" and by["device_stats"][-1]["fault"] == fault_id
    hello = by["hello"][-1]  # the last boot's: a hard fault's and the watchdog's are a second one
    at_boot = fault not in ("imu-stuck", "imu-zeros")  # those strike as it runs, after its hello
    assert hello["fault"] == (fault_id if at_boot else "none") and hello["reset_cause"] == cause, hello
    assert len(by["hello"]) == (2 if cause != "power_on" else 1)
    # motors off: the bridges, and every duty it reports from the fault on
    assert list(dev._s.pwm_counts) == [0, 0]
    assert all(f["duty_left"] == f["duty_right"] == 0.0 for f in by["motor"][-10:])
    # commands refused but for diagnostics
    acks = {f["cmd_id"]: f["status"] for f in by["ack"]}
    assert acks == {0x41: "fault", 0x42: "fault", 0x43: "ok"}, acks
    if fault in ("imu-stuck", "imu-zeros", "hard-fault", "stall"):  # it ran, then stopped and fell
        assert by["heartbeat"][0]["state"] == "running"


@pytest.mark.parametrize("fault", list(REASONS))
def test_twr_info_prints_the_reason_and_the_last_reset_in_one_line(fault):
    _, words, cause = REASONS[fault]
    r = run_twr("info", f"sim:twip?fast=1&seed=3&fault={fault}", "--seconds", "1.5")
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())  # rich wraps the line at the terminal's width
    reset = {"power_on": "power-on", "watchdog": "watchdog", "hard_fault": words}[cause]
    assert "state fault" in text and f"fault: {words}; last reset: {reset}; clock: simulated, 168 MHz" in text, text


def test_a_healthy_robot_says_so_in_the_same_line():
    r = run_twr("info", "sim:twip?fast=1&seed=3", "--seconds", "1")
    text = " ".join(r.stdout.split())
    assert r.returncode == 0 and "no fault; last reset: power-on; clock: simulated, 168 MHz" in text, text
    assert "received bytes lost: 0 (ring full), 0 (UART overrun)" in text


def test_identify_run_refuses_a_rig_that_hard_faulted(tmp_path):
    r = run_twr("identify", "run", "sim:motor-rig?fast=1&fault=hard-fault", "--protocol", "quick",
                "--out", tmp_path / "r")
    assert r.returncode == 2, r.stdout + r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "the device reports a fault: hard fault at 0x08000C48 (CFSR 0x00010000" in line and "no verdict" in line
    assert not (tmp_path / "r" / "params.json").exists()


def _system(spi_max_hz: int) -> list[dict]:
    dev = Device("twip", seed=3, spi_max_hz=spi_max_hz)  # the image's own streams
    msgs = _run(dev, 60.0)
    assert abs(dev.plant.x[2]) < 0.05  # balancing, as it would on the robot
    return [m.fields for m in msgs if m.name == "system"]


def test_the_schedule_fits_the_stm32_at_its_spi_clocks_and_not_at_656_khz():
    """60 s of balance: with the driver's clocks (sensor reads at 20 MHz, which SPI1 makes
    10.5 MHz; registers at 1 MHz, made 656 kHz) every task runs in time and the CPU is
    mostly idle; the board that read its sensors at 656 kHz overran (#31 item 1)."""
    fits = _system(0)
    load = np.array([s["cpu_load"] for s in fits[2:]])
    assert fits[-1]["overruns"] == 0 and load.max() <= 0.5, (load.max(), fits[-1])
    slow = _system(84_000_000 // 128)
    assert slow[-1]["overruns"] > 1000 and slow[-1]["task_gyro"] > 0.5, slow[-1]


def test_the_mpu9250_model_answers_as_the_datasheet_says():
    """The part on the simulated bus: WHO_AM_I 0x71 at 1 MHz, zeros above it (registers take
    1 MHz at most) or before its start-up time; the sensors read at up to 20 MHz."""
    from twr.firmware._host import ffi, lib

    m, rng = ffi.new("twr_sim_mpu_t *"), ffi.new("twr_sim_rng_t *")
    lib.twr_sim_seed(rng, 1)
    m.start_ns = 11_000_000
    lib.twr_sim_mpu_reset(m, 0)
    zero = [0.0, 0.0, 0.0]

    def read(reg, n, t_ns, hz):
        buf = ffi.new("uint8_t[]", [reg | 0x80] + [0] * n)
        lib.twr_sim_mpu_spi(m, rng, t_ns, hz, buf, n + 1, zero, [0.0, 0.0, 9.80665], 0)
        return list(buf)[1:]

    assert read(0x75, 1, 5_000_000, 1_000_000) == [0]          # still starting up
    assert read(0x75, 1, 20_000_000, 1_000_000) == [0x71]
    assert read(0x75, 1, 20_000_000, 2_000_000) == [0]         # too fast for a register
    m.inv_a[8], m.model_accel_fs_g = 1.0, 2.0                   # 1 count per m/s² on z
    assert read(0x3F, 2, 21_000_000, 20_000_000) != [0, 0]    # ACCEL_ZOUT at 20 MHz
    assert read(0x3F, 2, 22_000_000, 30_000_000) == [0, 0]    # but not at 30 MHz
    buf = ffi.new("uint8_t[]", [0x1B, 0x18])                     # GYRO_CONFIG written at 1 MHz
    lib.twr_sim_mpu_spi(m, rng, 23_000_000, 1_000_000, buf, 2, zero, zero, 0)
    assert read(0x1B, 1, 24_000_000, 1_000_000) == [0x18]


def test_the_current_sensors_zero_is_measured_at_boot_and_set_by_the_pc():
    """The rig's ACS712 reads 20 mA at 0 A (its offset): the zero the firmware measured at
    boot with the bridges off holds it, set_current_zero sets one, 0 measures it again."""
    from twr.sim_devices.sensors import CurrentSensor

    lsb = CurrentSensor().lsb_a
    dev = Device("motor-rig", seed=1, rates={"device_stats": 10.0})

    def zeros(commands=()):
        stats = [m.fields for m in _run(dev, 1.0, commands) if m.name == "device_stats"]
        return stats[-1]["current_zero_left"], stats[-1]["current_zero_right"]

    # the mean of 64 conversions of 0.03 A rms noise (6.9 counts): σ 0.86 count, 4σ 3.5
    measured = np.array(zeros())
    assert np.all(np.abs(measured - (2048 + 0.020 / lsb)) <= 3.5), measured
    left, right = zeros([("set_current_zero", {"zero_left": 2100, "zero_right": 0})])
    assert left == 2100 and abs(right - measured[1]) <= 3.5
    again = np.array(zeros([("set_current_zero", {"zero_left": 0, "zero_right": 0})]))
    assert np.all(np.abs(again - measured) <= 3.5), (again, measured)
