"""Processor in the loop: the simulated board's pendulum and sensors (C, the SITL's, of a
:class:`~twr.sim_devices.device.Device`) closed over the pendulum's PIL image running on
QEMU's emulated Cortex-M4F.

Each 1 ms tick the PC turns the plant's state into raw counts (the MPU9250's mean of eight
gyro reads and its accelerometer, the encoders, the current ADCs), sends them to the board
as ``pil_sensors`` on its USART2, waits for the ``pil_actuators`` the board answers with
(the firmware ran its tick: ``twr_twip_tick``, the same C the SITL calls) and drives the
plant with that PWM: lock step, so the emulator's speed changes nothing the plant sees.
For its first ``BOOT_TICKS`` the robot stands still in its stand while the firmware takes
the gyro's zero, as at power-up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field


from twr.common.errors import UserError
from twr.firmware._host import ffi, lib
from twr.link import Decoder, encode
from twr.models.imu import ImuErrorModel
from twr.models.motor import MotorParams
from twr.models.pendulum import TwipParams

from .device import Device
from .qemu import FrameStart, QemuBoard

TICK_S = 1e-3
BOOT_TICKS = 500       # the firmware's still period at power-up (TWR_BOOT_STILL_MS)
ANSWER_TIMEOUT_S = 5.0  # the board's answer to one tick
PLANT_USART = 1         # USART2


@dataclass
class PilRecord:
    """What crossed the plant link: per tick the readings sent and the PWM answered."""

    sensors: list[tuple] = field(default_factory=list)  # (gx, gy, gz, ax, ay, az, enc_l, enc_r, adc_l, adc_r)
    pwm: list[tuple[int, int]] = field(default_factory=list)
    pwm_top: int = 0
    cycles: list[int] = field(default_factory=list)  # the board's cycle count per tick
    pitch_rad: list[float] = field(default_factory=list)  # the plant's true pitch after each tick


class PilTwip:
    """The twip's plant on the PC, its firmware on ``board`` (a :class:`QemuBoard` booted
    with the PIL image and two USARTs)."""

    def __init__(self, board: QemuBoard, seed: int = 0, motor: MotorParams | None = None,
                 keep_record: bool = True) -> None:
        self.board = board
        self.motor = motor or MotorParams()
        # the SITL's twip of this seed, whose firmware stays idle: its plant, MPU9250,
        # encoders and current sensors are read at each tick's time and driven by the PWM
        # the PIL board answers
        self.device = Device("twip", seed=seed, rates={}, motor=self.motor)
        self._s, self.plant = self.device._s, self.device.plant
        self._g, self._a = ffi.new("int16_t[3]"), ffi.new("int16_t[3]")
        self._enc, self._adc = ffi.new("int32_t[2]"), ffi.new("uint16_t[2]")
        self.decoder = Decoder("binary")
        self.tick = 0
        self.record = PilRecord()
        self.keep_record = keep_record  # False: a long run keeps no per-tick record
        self.telemetry = bytearray()  # USART1's bytes, for whoever wants them
        self._wait_for_hello()

    def _wait_for_hello(self) -> None:
        """The board's hello on USART1: it has booted and listens on USART2."""
        deadline, dec = time.monotonic() + ANSWER_TIMEOUT_S, Decoder()
        while time.monotonic() < deadline:
            data = self.board.read(0.05, 0)
            self.telemetry += data
            if any(m.name == "hello" for m in dec.feed(data)):
                return
        raise UserError(f"the PIL board sent no hello within {ANSWER_TIMEOUT_S:g} s of its boot")

    def readings(self) -> tuple:
        """The tick's raw counts from the simulated board at the tick's time (the pendulum
        held still in its stand while booting)."""
        s = self._s
        lib.twr_sim_follow(s, self.tick * 1_000_000)
        lib.twr_sim_read_imu(s, self._g, self._a)
        lib.twr_sim_read_encoders(s, self._enc)
        lib.twr_sim_read_currents(s, self._adc)
        return (*self._g, *self._a, *self._enc, *self._adc)

    def step(self) -> tuple[int, int]:
        """One tick in lock step with the board; returns its PWM [count]."""
        r = self.readings()
        names = ("gx", "gy", "gz", "ax", "ay", "az", "enc_left", "enc_right", "adc_left", "adc_right")
        self.board.write(encode("pil_sensors", {"tick": self.tick, **dict(zip(names, r))},
                                seq=self.tick & 0xFFFF, t_us=self.tick * 1000), PLANT_USART)
        answer = self._answer()
        pwm = (answer["pwm_left"], answer["pwm_right"])
        top = answer["pwm_top"]
        s = self._s
        s.pwm_counts[0:2], s.pwm_top = list(pwm), top  # the bridges from now on
        s.let_go = self.tick + 1 >= BOOT_TICKS  # the board has its gyro's zero: the stand lets go
        self.record.pwm_top = top
        if self.keep_record:
            self.record.sensors.append(r)
            self.record.pwm.append(pwm)
            self.record.cycles.append(answer["cycles"])
            self.record.pitch_rad.append(float(self.plant.x[2]))
        self.tick += 1
        return pwm

    def _answer(self) -> dict:
        sock = self.board.socks[PLANT_USART]
        deadline = time.monotonic() + ANSWER_TIMEOUT_S
        sock.settimeout(ANSWER_TIMEOUT_S)
        try:
            while time.monotonic() < deadline:
                data = sock.recv(4096)
                if not data:
                    break
                for m in self.decoder.feed(data):
                    if m.name == "pil_actuators" and m.fields["tick"] == self.tick:
                        return m.fields
        except TimeoutError:
            pass
        finally:
            sock.setblocking(False)
        raise UserError(f"the PIL board did not answer tick {self.tick} within {ANSWER_TIMEOUT_S:g} s")

    def run(self, seconds: float) -> PilRecord:
        """Boot, then ``seconds`` of balancing."""
        for _ in range(BOOT_TICKS + round(seconds / TICK_S) - self.tick):
            self.step()
            if self.tick % 50 == 0:
                self.telemetry += self.board.read(0, 0)
        return self.record

    def serve(self, endpoint, stopped, duration_s: float | None = None) -> int:
        """Run in lock step until ``stopped()`` or ``duration_s`` of device time after the
        boot, relaying USART1 (the telemetry, the PC's commands) to ``endpoint`` every 10
        ticks; returns the bytes lost on the wire (no client)."""
        lost, start = 0, FrameStart(endpoint)
        end = None if duration_s is None else BOOT_TICKS + round(duration_s / TICK_S)
        while not stopped() and (end is None or self.tick < end):
            self.step()
            if self.tick % 10 == 0:
                data, lost_now = start(self.board.read(0, 0))
                lost += lost_now
                if data:
                    lost += endpoint.send(data, block=False)
                incoming = endpoint.poll(0)
                if incoming:
                    self.board.write(incoming, 0)
        return lost


def replay_on_host(record: PilRecord) -> tuple[list[tuple[int, int]], bytes]:
    """The host build of the firmware (the SITL's compiled core) fed ``record``'s readings
    tick by tick through the same ``twr_twip_tick`` the PIL board runs, set up as the
    board's main.c sets it up: its PWM per tick and its telemetry bytes."""
    from twr.firmware._host import ffi, lib
    from twr.models.constants import COUNTS_PER_REV
    from twr.models.laws import TwipSmc, TwipSofc
    from twr.models.pendulum import desired_pitch

    from .device import FALLEN_RAD, KI, KP, TWIP_KP, boot_rates
    from .firmware import Firmware, Triad, TwipProgram

    robot = TwipParams()
    nominal = ImuErrorModel.nominal(2000, 4)
    fw = Firmware("twip", "stm32f407", False, 0, 0.5, "smc", False)
    program = TwipProgram(TwipSmc(robot), TwipSofc(x2d=desired_pitch(robot)), MotorParams(),
                          Triad(nominal.gyro), Triad(nominal.accel), kp_still=KP, kp_balance=TWIP_KP,
                          ki=KI, fallen_rad=FALLEN_RAD, counts_per_rev=COUNTS_PER_REV)
    for name, hz in boot_rates("twip").items():
        fw.set_rate(name, hz, 0.0)
    fw.boot()
    tasks, r, pwm = ffi.new("twr_tasks_t *"), ffi.new("twr_readings_t *"), ffi.new("int32_t[2]")
    lib.twr_tasks_init(tasks, 0)
    r.gyro_fs_dps, r.accel_fs_g = nominal.gyro_fs_dps, nominal.accel_fs_g
    out, tx = [], bytearray(b"".join(f for _, f in fw.frames()))
    for k, s in enumerate(record.sensors):
        r.gyro[0:3], r.accel[0:3], r.encoder[0:2], r.current_adc[0:2] = s[0:3], s[3:6], s[6:8], s[8:10]
        lib.twr_twip_tick(program._p, fw._d, tasks, r, k, BOOT_TICKS, 168_000_000, record.pwm_top, pwm)
        out.append((pwm[0], pwm[1]))
        tx += b"".join(f for _, f in fw.frames())
    return out, bytes(tx)
