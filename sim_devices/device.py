"""A virtual device, sans I/O: the robot's C firmware (:mod:`.firmware`, SITL) on a
simulated robot; ``advance(dt)`` returns the frames it sent.

One :class:`Device` plays the Arduino Due robot (``twmr``), the STM32 pendulum (``twip``)
or the motor rig (``motor-rig``).  Each 1 ms tick turns the plant's state into raw counts
(the MPU9250, the encoders, the current ADC), hands them to the firmware, ticks it and
drives the plant with its PWM duty; the firmware's control tasks run every 10 ms (Section
5.4).  The eight 125 µs gyro reads of each tick are represented by one read with the noise
of their mean.  What stays here: the plants and sensor models, the person who holds,
turns and picks up the robot, the disturbances, the modelled task costs of the ``system``
message, and the firmwares that print (plotter, Teleplot, JSON lines) instead of speaking twr.
"""

from __future__ import annotations

import json
import math
from collections import Counter, deque
from dataclasses import replace

import numpy as np

from twr.link.laws import laws_of
from twr.link.frame import Message, decode_frame
from twr.link.prints import PRINT_DIALECTS
from twr.models import constants
from twr.models.constants import COUNTS_PER_REV
from twr.models.drive import TRAJECTORIES, Twmr, TwmrParams, reference, tracking_error
from twr.models.laws import TwipSmc, TwipSofc
from twr.models.motor import MotorParams
from twr.models.pendulum import SECTION_5_5_X0, TABLE_6_1, Twip, TwipParams, desired_pitch

from twr.models.imu import G, ImuErrorModel, TriadCalibration

from .firmware import Firmware, Mahony, Triad, TwipProgram, TwmrProgram
from .imu import Imu
from .programme import CalibrationProgramme
from .robots import SOFC_X0, Rig, TwipDisturbance, TwmrDisturbance
from .sensors import CurrentSensor

KINDS = ("twmr", "twip", "motor-rig")
TICK = 1e-3  # physics and accelerometer task period [s]
FALLEN_RAD = constants.FALLEN_RAD  # the firmware's fall limit (models.constants)
TWIP_X0 = SECTION_5_5_X0
# Mahony's proportional gain in the firmwares [1/s]; while the pendulum balances its
# accelerometer reads the axle's acceleration too (up to 0.6 g as it catches itself), so at
# 2 the estimate follows it and the pendulum limit-cycles (#14); 0.3 trusts the gyro for ~3 s
KP = 2.0
TWIP_KP = 0.3
KI = 0.02  # the integral gain that learns the gyro bias [1/s²]
# the pendulum stands still in its stand this long at power-up (Section 5.5.2: "placed
# stationary ... and tilted"); the firmware measures the gyro's zero-rate output meanwhile
BOOT_STILL_S = 0.5
# the twmr's heading follows the gyro instead of the wheels when the two turns of a 10 ms
# task differ by more than this [rad] (0.4 rad/s; one count of both wheels is 0.0017 rad)
SLIP_RAD = 0.004
TRACE_ROWS = 12000  # 10 minutes of the capture's estimate-beside-truth trace at 20 Hz

# control laws each firmware runs (set_mode's controller field); the first one at boot
PLOTTER_MESSAGE = {"twip": "twip_state", "twmr": "twmr_pose", "motor-rig": "motor_sample"}
DEFAULT_RATES = {  # Hz
    "twip": {"imu_raw": 100, "attitude": 20, "twip_state": 20, "encoders": 20, "motor": 20,
             "system": 10, "heartbeat": 1, "device_stats": 1},
    "twmr": {"imu_raw": 50, "twmr_pose": 20, "encoders": 20, "motor": 20, "attitude": 10,
             "heartbeat": 1, "device_stats": 1},
    "motor-rig": {"motor_sample": 100, "heartbeat": 1, "device_stats": 1},
}
# modelled execution time of each RTOS task on the 168 MHz STM32 [s]
TASK_COST = {"gyro": 18e-6, "accel": 12e-6, "attitude": 160e-6, "control": 110e-6,
             "telemetry": 900e-6, "system": 25e-6}
TASK_PERIOD = {"gyro": 125e-6, "accel": 1e-3, "attitude": 10e-3, "control": 10e-3,
               "telemetry": 50e-3, "system": 100e-3}


# a sensor that is dead: "imu" (every MPU9250 register reads 0: an unpowered or unwired
# part on the SPI bus), "encoder" (the counts never move), "current" (the ADC at its zero)
FAULTS = (None, "imu", "encoder", "current")


class Device:
    def __init__(self, kind: str, seed: int = 0, dialect: str | None = None,
                 trajectory: str = "circle", motor: MotorParams | None = None,
                 rates: dict | None = None, watchdog_s: float = 0.5, pwm_hz: float = 490.0,
                 serial: int | None = None, disturbance: float = 0.0,
                 slope_deg: float = 0.0, calibration_poses: int = 18, decay: str = "slow",
                 hold: bool = False, controller: str = "smc", fault: str | None = None) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown device {kind!r}; use one of {', '.join(KINDS)}")
        if kind != "motor-rig" and controller not in laws_of(kind):
            raise ValueError(f"the {kind} has no controller {controller!r}; use one of "
                             f"{', '.join(laws_of(kind))}")
        if fault not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; use one of {', '.join(f for f in FAULTS if f)}")
        self.kind = kind
        self.fault = fault  # a dead sensor: the firmware reads what a dead part gives it
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.dialect = dialect or ("text" if kind == "twmr" else "binary")
        self.motor_params = motor or MotorParams()
        self.watchdog_s = watchdog_s
        self.serial = serial if serial is not None else 1000 + seed
        self.t = 0.0       # physics time [s]
        self.boot_t = 0.0  # physics time of the last boot: the wire's clock starts there
        self.resets = 0
        # the firmware's link runtime and state machine; hold: someone holds the robot where
        # it starts (the twip tilted at x0) until the PC sends set_mode run, as a user does
        # while uploading gains.  A firmware that prints speaks binary inside: _print
        # renders each frame it sends
        self.fw = Firmware(kind, self.board, self.dialect == "text", self.serial, watchdog_s,
                           controller if kind != "motor-rig" else "smc", hold)
        for name, hz in (DEFAULT_RATES[kind] if rates is None else rates).items():
            self.fw.set_rate(name, hz, 0.0)
        self._printed: Counter = Counter()  # what a firmware that prints printed
        self._out: list[tuple[str, bytes]] = []
        # the pendulum's firmware sets the gyro to ±2000 °/s: catching itself from 0.4363 rad
        # the body turns at up to 15 rad/s (860 °/s), past the ±500 °/s the others use
        self.imu_model = ImuErrorModel.draw(self.rng, gyro_fs_dps=2000 if kind == "twip" else 500)
        self.imu = Imu(self.imu_model, self.rng)
        self.current_sensor = CurrentSensor()
        nominal = ImuErrorModel.nominal(self.imu_model.gyro_fs_dps, self.imu_model.accel_fs_g)
        self._triads = (Triad(nominal.gyro), Triad(nominal.accel))  # what the firmware applies to raw counts
        self.programme: CalibrationProgramme | None = None
        self._imu_last = (np.zeros(3, np.int16), np.zeros(3, np.int16))
        self._imu_on = self._imu_wanted()
        # the firmware runs the paper's filter; the balancing pendulum's trusts its
        # accelerometer less, since the axle's acceleration is a large part of what it reads
        self.fusion = Mahony(kp=KP, ki=KI)
        # what the gyro (125 µs) and accelerometer (1 ms) tasks accumulate for the attitude task
        self.estimate_trace: deque = deque(maxlen=TRACE_ROWS)  # see _trace
        self.trajectory = trajectory
        self.disturbance_level, self.slope_deg = disturbance, slope_deg
        self.calibration_poses = calibration_poses  # poses a person turns it through (0: none)
        self._setup_robot(controller, pwm_hz, decay)
        self.fw.boot()
        self._drain()

    def _setup_robot(self, controller: str, pwm_hz: float, decay: str) -> None:
        """The plant, the disturbance and the firmware's program of ``self.kind``."""
        kind, trajectory, disturbance = self.kind, self.trajectory, self.disturbance_level
        if kind == "twip":
            # the robot of the controller's chapter: Table 5.1 and (5.1) for the SMC, Table 6.1
            # and (6.1) with the body's and wheels' friction for the SOFC, which counts on them
            robot, x0 = (TwipParams(), TWIP_X0) if controller == "smc" else (TABLE_6_1, SOFC_X0)
            self.plant = Twip(replace(robot, slope_rad=math.radians(self.slope_deg)), motor=self.motor_params,
                              x0=x0)
            smc, sofc = TwipSmc(self.plant.p), TwipSofc(x2d=desired_pitch(self.plant.p))
            self.disturb = TwipDisturbance(self.rng, disturbance) if disturbance else None
            # the firmware's program: attitude, fall detection, the law, the duty with the
            # motors' Coulomb torque fed forward; the filter and the readings are its own
            self.program = TwipProgram(smc, sofc, self.motor_params, *self._triads, kp_still=KP,
                                       kp_balance=TWIP_KP, ki=KI, fallen_rad=FALLEN_RAD,
                                       counts_per_rev=COUNTS_PER_REV)
            self.fusion = self.program.fusion
            self._boot_still()
        elif kind == "twmr":
            qd0, q0 = TRAJECTORIES[trajectory]
            self.plant = Twmr(motor=self.motor_params, q0=q0)
            tw = TwmrParams()
            self.disturb = TwmrDisturbance(self.rng, disturbance) if disturbance else None
            self._phi_psi = (None, None)
            # the firmware's program: odometry with gyrodometry from the start pose it was
            # placed at, the reference trajectory, the law, the wheels' PIs
            self.program = TwmrProgram(trajectory, qd0, q0, tw, self.motor_params, *self._triads,
                                       kp=KP, ki=KI, slip_rad=SLIP_RAD, counts_per_rev=COUNTS_PER_REV)
            self.fusion = self.program.fusion
            self._boot_still()
        else:
            self.plant = Rig(self.motor_params, pwm_hz=pwm_hz, decay=decay)
            self.decay = decay
            self._charge = 0.0  # the motor's charge at the last tick [C]
            self.fw.supply_v = self.motor_params.supply_v  # what the board's supply divider reads

    # ----------------------------------------------------------- the firmware's state
    board = property(lambda self: "arduino-due" if self.kind == "twmr" else "stm32f407")
    smc = property(lambda self: replace(TwipSmc(self.plant.p), **self.program.smc_gains),
                   doc="The pendulum's SMC as its firmware runs it (Section 5.5's, or uploaded).")
    q_d = property(lambda self: np.array(self.program.q_d), doc="The twmr's reference posture.")
    mode = property(lambda self: self.fw.mode, lambda self, v: setattr(self.fw, "mode", v))
    state = property(lambda self: self.fw.state, lambda self, v: setattr(self.fw, "state", v))
    controller = property(lambda self: self.fw.controller)
    held = property(lambda self: self.fw.held)
    duty = property(lambda self: self.fw.duty, lambda self, v: setattr(self.fw, "duty", v))
    gains = property(lambda self: self.fw.gains)
    calibration = property(lambda self: self.fw.calibration)
    watchdog_trips = property(lambda self: self.fw.watchdog_trips)
    frames_dropped = property(lambda self: self.fw.frames_dropped,
                              lambda self, v: setattr(self.fw, "frames_dropped", v))
    rx_errors = property(lambda self: self.fw.rx_errors,
                         doc="Received commands rejected (CRC, unknown id), as the firmware counted them.")

    @property
    def sent(self) -> dict[str, int]:
        """Frames sent since power-up, by message (printed ones, for a firmware that prints)."""
        return dict(self._printed) if self.dialect in PRINT_DIALECTS else self.fw.sent

    def _now(self) -> float:
        """The board's clock: seconds since its last boot."""
        return self.t - self.boot_t

    # ----------------------------------------------------------- output
    def emit(self, name: str, fields: dict) -> None:
        """Send one message now, through the firmware's encoder (hello: the firmware's own)."""
        if name == "hello":
            self.fw.hello(self._now())
        else:
            self.fw.send(name, fields, self._now())
        self._drain()

    def _drain(self) -> None:
        """Take what the firmware queued for the UART."""
        frames = self.fw.frames()
        if not frames:
            return
        if self.dialect not in PRINT_DIALECTS:
            self._out += frames
            return
        for name, frame in frames:
            msg = decode_frame(frame[:-1])
            if isinstance(msg, Message):
                self._print(name, msg.fields)

    @property
    def rates(self) -> dict[str, float]:
        """Each stream's rate [Hz] as the firmware's scheduler holds it."""
        return self.fw.rates

    def set_rate(self, name: str, hz: float) -> None:
        """Stream ``name`` at ``hz`` (0 stops it), from now on."""
        self.fw.set_rate(name, hz, self._now())
        self._imu_on = self._imu_wanted()

    def _imu_wanted(self) -> bool:
        """The bench rig's IMU runs only while someone streams its readings."""
        return self.kind != "motor-rig" or self.rates.get("imu_raw", 0) > 0 \
            or self.rates.get("attitude", 0) > 0

    def _print(self, name: str, fields: dict) -> None:
        """A firmware that prints instead of speaking twr (``--dialect plotter|teleplot|jsonl``):
        it answers no command, and prints its key message (plotter), every number as a
        Teleplot variable, or each message as a JSON line."""
        if name in ("ack", "pong", "device_stats"):
            return
        t_ms = int(round((self.t - self.boot_t) * 1000))
        if name == "hello":
            if self.dialect == "teleplot":  # a boot banner: console text to Teleplot
                self._out.append((name, f"{self.kind} firmware {fields['firmware']} booted\r\n".encode()))
            return
        nums = {k: v for k, v in fields.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
        if self.dialect == "plotter":
            if name != PLOTTER_MESSAGE[self.kind]:
                return
            line = " ".join([f"t_ms:{t_ms}"] + [f"{k}:{v:.6g}" for k, v in nums.items()])
        elif self.dialect == "teleplot":
            line = "\r\n".join(f">{name}.{k}:{t_ms}:{v:.6g}" for k, v in nums.items())
        else:
            line = json.dumps({"msg": name, "t_ms": t_ms, **fields}, separators=(",", ":"))
        self._printed[name] += 1
        self._out.append((name, (line + "\r\n").encode()))

    def reset(self) -> None:
        """A reset of the microcontroller (brown-out, watchdog, the reset button): its clock
        and frame counters restart, it forgets the PC and says hello with seq 0.  The
        robot's physics go on."""
        self.boot_t = self.t
        self.resets += 1
        self.fw.boot()
        self._drain()

    # ----------------------------------------------------------- input
    def receive(self, data: bytes) -> None:
        if self.dialect in PRINT_DIALECTS:
            return  # a firmware that prints reads no command, so it has no PC watchdog either
        for ev in self.fw.rx(data, self._now()):
            self._command(ev)
        self._drain()

    def _command(self, ev) -> None:
        """What stays outside the firmware when it has acted on a command: the robot's
        programs take theirs (gains, the IMU's model, letting go to balance); the person
        holding the robot picks it up when it has fallen, turns it through a calibration, or
        holds it still while the PC checks an upload."""
        if self.kind != "motor-rig":
            self.program.event(self.fw, ev)
        if ev.name == "set_mode":
            if ev.state == "fallen" and self.mode == "run":
                self.plant.stand_up()  # picked up, held upright, let go; the gains stay in RAM
            if self.mode == "calibrate":
                self.programme = CalibrationProgramme(self.rng, start=self.t,
                                                      poses=self.calibration_poses)
            else:
                self.programme = None
        elif ev.name == "set_stream_rate":
            self._imu_on = self._imu_wanted()
        elif ev.name == "set_calibration":
            if self.kind == "motor-rig":  # the rig's attitude, for whoever streams it
                self._triads = _triads_from(self.calibration)
                self.fusion.reset_bias()
            if self.programme is not None:
                self.programme.hold(self.t)  # "hold it still" while the PC checks the upload

    # ----------------------------------------------------------- time
    def advance(self, dt: float) -> list[tuple[str, bytes]]:
        """Run ``dt`` seconds of device time; return the (message, frame) pairs sent."""
        end = self.t + dt
        while self.t + TICK <= end + 1e-12:
            self._tick()
        out, self._out = self._out, []
        return out

    def _tick(self) -> None:
        t = self.t
        k = round(t / TICK)
        if self.programme is not None:
            omega, force = self.programme.truth(t)
            if self.programme.done(t) and self.state == "calibrating":
                # done: the person puts it down in the last pose and lets go of nothing
                # until the PC changes mode (the robot is still in their hands)
                self.mode, self.state = "idle", "idle"
        elif self.kind == "twip":
            omega, force = self.plant.imu_truth()
        elif self.kind == "twmr":
            omega, force = np.array([0.0, 0.0, self.plant.w]), np.array([0.0, 0.0, G])
        else:
            omega, force = np.zeros(3), np.array([0.0, 0.0, G])
        # the bench rig carries an IMU only for whoever asks for its readings: sampling it
        # when nobody does would cost a third of the rig's simulation for nothing
        imu_on = self._imu_on
        if imu_on:
            self._imu_read(omega, force)
        else:  # the noise it would have drawn: the rig's other noise stays as it was
            self.rng.standard_normal(9)
        if k % 10 == 0:
            self._control(imu_on)
        self._physics()
        self.t = (k + 1) * TICK
        if self.kind == "motor-rig":
            self._rig_sensors()
        self._telemetry()

    def _counts(self) -> tuple[int, ...]:
        """The encoder counts the firmware reads (stuck at 0 with the ``encoder`` fault)."""
        motors = [self.plant.motor] if self.kind == "motor-rig" else self.plant.motors
        return tuple(0 if self.fault == "encoder" else m.count for m in motors)

    def _imu_si(self) -> tuple[np.ndarray, np.ndarray]:
        """Gyro [rad/s] and accel [m/s²] as the firmware sees them (calibrated if told so)."""
        g, a = self._imu_last
        gyro, accel = self._triads
        return gyro.apply(g), accel.apply(a)

    def _imu_read(self, omega: np.ndarray, force: np.ndarray) -> None:
        """One 1 ms reading (the mean of eight gyro reads), kept for the attitude task."""
        self._imu_last = g, a = self.imu.sample(omega, force, TICK, average_over=8)
        if self.fault == "imu":
            self._imu_last = g, a = np.zeros(3, np.int16), np.zeros(3, np.int16)
        if self.kind != "motor-rig":  # the rig's attitude task reads the last one
            self.program.read(g, a)

    def _boot_still(self) -> None:
        """A robot's power-up, standing still where it starts (the pendulum tilted at x0 in
        its stand): the firmware averages ``BOOT_STILL_S`` of IMU readings, keeps the gyro's
        mean as its zero-rate output and takes its first attitude from the mean
        accelerometer reading."""
        force = self.plant.imu_truth()[1] if self.kind == "twip" else np.array([0.0, 0.0, G])
        still = np.zeros(3)
        for _ in range(round(BOOT_STILL_S / TICK)):
            self._imu_read(still, force)
        self.program.boot()

    def _trace(self, estimate: np.ndarray, true: np.ndarray) -> None:
        """Every 50 ms: the firmware's state estimate beside the true one, for the capture's
        ground truth (the last ``TRACE_ROWS``)."""
        if round(self.t / TICK) % 50 == 0:
            self.estimate_trace.append((round(self.t, 3), *(float(v) for v in estimate),
                                        *(float(v) for v in true)))

    def _control(self, imu_on: bool = True) -> None:
        """The 10 ms attitude and control tasks."""
        if self.kind == "twip":
            if self.disturb is not None:
                self.plant.tau_m, self.plant.tau_w = self.disturb(self.t, self.plant.x)
            self.program.control(self.fw, *self._counts(), self.programme is not None)
            self._trace(self.program.x, self.plant.x)
            return
        if self.kind == "twmr":
            if self.disturb is not None:  # the floor's and the load's share, from the true pose
                v_d, w_d = reference(self.trajectory, self.t)
                self._phi_psi = self.disturb(self.t, tracking_error(self.plant.q, self.q_d), v_d, w_d)
            self.program.control(self.fw, *self._counts(), self.programme is not None)
            self._trace(self.program.q, self.plant.q)
            return
        if imu_on:
            gyro, accel = self._imu_si()
            self.fusion.update(gyro, accel, 10 * TICK)

    def _physics(self) -> None:
        if self.programme is not None or self.held:
            return  # the robot is in someone's hands
        if self.kind == "motor-rig":
            self.plant.step(self.duty[0], TICK)
        elif self.kind == "twmr":
            self.plant.step(tuple(self.duty), TICK, *self._phi_psi)
        else:
            self.plant.step(tuple(self.duty), TICK)

    # ----------------------------------------------------------- telemetry
    def _rig_sensors(self) -> None:
        """The rig's encoder, and its current ADC read over the tick (the board's ADC
        oversamples: the mean current of the tick, PWM ripple and all)."""
        m = self.plant.motor
        mean_i = (m.charge - self._charge) / TICK
        self._charge = m.charge
        adc = self.current_sensor.adc(mean_i, self.rng)
        self.fw.rig_sensors(self._counts()[0], self.current_sensor.zero_count if self.fault == "current" else adc)

    def _telemetry(self) -> None:
        now = self._now()
        for name in self.fw.tick(now):  # the firmware sends heartbeat, device_stats, motor_sample
            fields = self._fields(name)
            if fields is not None:
                self.fw.send(name, fields, now)
        self._drain()

    def _fields(self, name: str) -> dict | None:
        rng = self.rng
        if name == "imu_raw":
            g, a = self._imu_last
            return {"gx": int(g[0]), "gy": int(g[1]), "gz": int(g[2]), "ax": int(a[0]),
                    "ay": int(a[1]), "az": int(a[2]), "gyro_fs_dps": self.imu_model.gyro_fs_dps,
                    "accel_fs_g": self.imu_model.accel_fs_g}
        if name == "attitude":
            q = self.fusion.q
            r, p, y = self.fusion.euler
            return {"qw": q[0], "qx": q[1], "qy": q[2], "qz": q[3], "roll": r, "pitch": p, "yaw": y}
        if self.kind == "motor-rig":
            return None
        motors = self.plant.motors
        if name == "encoders":
            left, right = self._counts()
            return {"left": left, "right": right}
        if name == "motor":
            dead = self.fault == "current"
            return {"duty_left": self.duty[0], "duty_right": self.duty[1],
                    "current_left": 0.0 if dead else self.current_sensor.read(motors[0].current, rng),
                    "current_right": 0.0 if dead else self.current_sensor.read(motors[1].current, rng)}
        if name == "twip_state" and self.kind == "twip":
            x = self.plant.x
            return {"x1": x[0], "x2": x[1], "x3": x[2], "x4": x[3], "sigma": self.program.sigma,
                    "u": self.program.u}
        if name == "twmr_pose" and self.kind == "twmr":
            pr = self.program
            q, qd, (u1, u2) = pr.q, self.q_d, pr.u
            return {"x": q[0], "y": q[1], "theta": q[2], "x_d": qd[0], "y_d": qd[1], "theta_d": qd[2],
                    "v": self.plant.v, "omega": self.plant.w, "v_d": pr.v_d, "omega_d": pr.w_d,
                    "u1": u1, "u2": u2, "sigma1": pr.sigma[0], "sigma2": pr.sigma[1]}
        if name == "system" and self.kind == "twip":
            util = {k: TASK_COST[k] / TASK_PERIOD[k] * (1 + 0.05 * rng.standard_normal()) for k in TASK_COST}
            return {"cpu_load": min(1.0, sum(util.values())), "task_gyro": util["gyro"],
                    "task_accel": util["accel"], "task_attitude": util["attitude"],
                    "task_control": util["control"], "task_telemetry": util["telemetry"],
                    "task_system": util["system"], "overruns": 0}
        return None

    # ----------------------------------------------------------- ground truth
    def truth(self) -> dict:
        out = {"device": self.kind, "seed": self.seed, "dialect": self.dialect, "t_s": self.t,
               "frames_sent": self.sent, "imu": self.imu_model.as_dict(),
               "motor": {**self.motor_params.as_dict(), "shaft": "output"},
               "watchdog_trips": self.watchdog_trips, "resets": self.resets,
               "disturbance_level": self.disturbance_level, "slope_deg": self.slope_deg}
        if self.kind == "motor-rig":
            out["motor"]["bridge_decay"] = self.decay
        if self.kind == "twip":
            out["state"] = [float(v) for v in self.plant.x]
            out["controller"] = self.controller
        elif self.kind == "twmr":
            out["controller"] = self.controller
            out["pose"] = [float(v) for v in self.plant.q]
            out["pose_desired"] = [float(v) for v in self.q_d]
        if self.kind != "motor-rig":
            names = ("x1", "x2", "x3", "x4") if self.kind == "twip" else ("x", "y", "theta")
            out["estimate_trace"] = {
                "columns": ["t_s", *(f"{n}_firmware" for n in names), *(f"{n}_true" for n in names)],
                "rows": [list(r) for r in self.estimate_trace],
                "about": "every 50 ms, the state the firmware estimated (attitude filter, encoders) "
                         f"beside the true one; the last {TRACE_ROWS} rows"}
        return out


def _triads_from(cal: dict) -> tuple[Triad, Triad]:
    """(gyro, accel) error models from the fields of a ``set_calibration`` message."""
    acc = TriadCalibration(tuple(cal[f"acc_scale_{a}"] for a in "xyz"),
                           tuple(cal[f"acc_mis_{k}"] for k in ("yz", "zy", "zx")),
                           tuple(cal[f"acc_bias_{a}"] for a in "xyz"), "m/s^2")
    gyr = TriadCalibration(tuple(cal[f"gyro_scale_{a}"] for a in "xyz"),
                           tuple(cal[f"gyro_mis_{k}"] for k in ("yz", "zy", "xz", "zx", "xy", "yx")),
                           tuple(cal[f"gyro_bias_{a}"] for a in "xyz"), "rad/s")
    return Triad(gyr), Triad(acc)

