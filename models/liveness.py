"""Whether a robot's signals are alive, from the messages it streams: a verdict ("balanced",
a calibration pose, a motor's parameters) is only as good as the readings under it, and a
dead IMU reads all zeros, which a Mahony filter turns into a perfectly level robot.

:class:`Liveness` is fed every decoded message (name and fields) and says, per signal, what
it saw and whether that can be a working sensor:

* the accelerometer (``imu_raw``): its mean magnitude near 1 g (a robot standing, balancing
  or turned by hand feels gravity) and readings that change;
* the gyroscope (``imu_raw``): readings that change (a MEMS gyro's noise alone moves its
  counts every sample);
* encoders (``encoders``, ``motor_sample``): counts that change while a duty is applied;
* current sensors (``motor``, ``motor_sample``): a current that is not zero while driven.

A signal never streamed is "unseen", not dead: the verdict says what it did not check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .imu import ACCEL_LSB_PER_G

G_BAND = (0.5, 1.5)   # mean |a| [g] of a robot on earth: standing, balancing, turned by hand
MIN_SAMPLES = 20      # readings before any judgement (0.2 s of imu_raw at 100 Hz)
DRIVEN_DUTY = 0.15    # |duty| that turns a free or loaded wheel (the rig breaks away at ~0.05)
DRIVEN_SAMPLES = 50   # driven samples before an encoder or current sensor is judged
MIN_CURRENT_A = 0.01  # a driven motor draws tens of mA at the very least (no-load 0.2 A)


@dataclass
class _Span:
    """Min and max of each axis, the count, and a running sum."""
    lo: list = field(default_factory=lambda: [math.inf] * 3)
    hi: list = field(default_factory=lambda: [-math.inf] * 3)
    n: int = 0
    total: float = 0.0

    def add(self, values, scalar: float = 0.0) -> None:
        for i, v in enumerate(values):
            self.lo[i], self.hi[i] = min(self.lo[i], v), max(self.hi[i], v)
        self.n += 1
        self.total += scalar

    @property
    def changes(self) -> bool:
        return any(h > lo for lo, h in zip(self.lo, self.hi))


class Liveness:
    """Feed it ``(name, fields)`` of every message; :meth:`dead` lists the signals that
    cannot be a working sensor, :meth:`alive` the ones checked and found working."""

    def __init__(self) -> None:
        self.accel, self.gyro = _Span(), _Span()
        self.encoders = {"left": _Span(), "right": _Span()}  # while that motor was driven
        self.currents = {"left": _Span(), "right": _Span()}
        self._duty = {"left": 0.0, "right": 0.0}  # the last applied duty of each motor
        self._sides = ("left", "right")  # the rig's motor_sample has one motor: ("",)

    def feed(self, name: str, f: dict) -> None:
        if name == "imu_raw":
            lsb = ACCEL_LSB_PER_G.get(int(f.get("accel_fs_g", 0)))
            a = (f["ax"], f["ay"], f["az"])
            self.accel.add(a, math.sqrt(sum(x * x for x in a)) / lsb if lsb else math.nan)
            self.gyro.add((f["gx"], f["gy"], f["gz"]))
        elif name == "motor":
            self._duty = {"left": f["duty_left"], "right": f["duty_right"]}
            for side in ("left", "right"):
                if abs(self._duty[side]) >= DRIVEN_DUTY:
                    self.currents[side].add((abs(f[f"current_{side}"]),))
        elif name == "encoders":
            for side in ("left", "right"):
                if abs(self._duty[side]) >= DRIVEN_DUTY:
                    self.encoders[side].add((f[side],))
        elif name == "motor_sample":
            self._sides = ("",)
            if abs(f["duty"]) >= DRIVEN_DUTY:
                self.encoders.setdefault("", _Span()).add((f["count"],))
                self.currents.setdefault("", _Span()).add((abs(f["current"]),))

    # ------------------------------------------------------------- verdicts
    def dead(self) -> list[str]:
        """One line per dead signal, saying what it read and what a working one reads."""
        out = []
        if self.accel.n >= MIN_SAMPLES and not self.accel.changes and not self.gyro.changes:
            out.append(f"the IMU's counts never changed over {self.accel.n} imu_raw samples (ax, ay, az stuck "
                       f"at {_stuck(self.accel)}; gx, gy, gz at {_stuck(self.gyro)}), where gravity and noise "
                       "move them: the IMU is dead, not answering, or its reads fail")
        elif self.accel.n >= MIN_SAMPLES:
            g = self.accel.total / self.accel.n
            if not self.accel.changes:
                out.append(f"the accelerometer's counts never changed over {self.accel.n} imu_raw samples "
                           f"(ax, ay, az stuck at {_stuck(self.accel)}): the IMU is dead, not answering, or "
                           "its reads fail")
            elif not (G_BAND[0] <= g <= G_BAND[1]):
                out.append(f"the accelerometer reads a mean |a| of {g:.2f} g over {self.accel.n} imu_raw "
                           f"samples, where gravity alone gives 1 g: the IMU is dead, misconfigured (its full "
                           "scale) or its reads fail")
        if self.gyro.n >= MIN_SAMPLES and not self.gyro.changes and self.accel.changes:
            out.append(f"the gyroscope's counts never changed over {self.gyro.n} imu_raw samples (gx, gy, gz "
                       f"stuck at {_stuck(self.gyro)}), where its noise alone moves them: the IMU is dead or "
                       "its reads fail")
        for side in self._sides:
            enc, cur = self.encoders.get(side, _Span()), self.currents.get(side, _Span())
            which = f"the {side} " if side else "the "
            if enc.n >= DRIVEN_SAMPLES and not enc.changes:
                out.append(f"{which}encoder's count did not change in {enc.n} samples while its motor was driven "
                           f"(|duty| ≥ {DRIVEN_DUTY:g}): the encoder is dead or unplugged, or the motor did not turn")
            if cur.n >= DRIVEN_SAMPLES and cur.hi[0] < MIN_CURRENT_A:
                out.append(f"{which}current sensor read at most {cur.hi[0] * 1000:.1f} mA in {cur.n} samples while "
                           f"its motor was driven (|duty| ≥ {DRIVEN_DUTY:g}): the sensor or the motor's wiring is dead")
        return out

    def alive(self) -> list[str]:
        """The signals checked and found working, for the verdict to name ("IMU |a| 1.00 g")."""
        out = []
        if self.accel.n >= MIN_SAMPLES and self.accel.changes:
            out.append(f"accelerometer (mean |a| {self.accel.total / self.accel.n:.2f} g)")
        if self.gyro.n >= MIN_SAMPLES and self.gyro.changes:
            out.append("gyroscope (its counts move)")
        for kind, spans in (("encoders", self.encoders), ("current sensors", self.currents)):
            if any(s.n >= DRIVEN_SAMPLES for s in spans.values()):
                out.append(f"{kind} (respond to duty)")
        return out


def _stuck(span: _Span) -> str:
    return ", ".join(f"{v:g}" for v in span.lo)
