"""The parts of the robots' C firmware (``firmware/core``) that the virtual devices run
today, through the host build ``twr.models._core``: the attitude filter, the IMU error
model the firmware applies to raw counts, the stream scheduler and the command watchdog.
Command handling, the task schedule and the estimators' glue are still
:class:`~twr.sim_devices.device.Device`'s (issue #22 moves them)."""

from __future__ import annotations

import numpy as np

from twr.models._core import ffi, lib
from twr.models.imu import TriadCalibration


def version() -> str:
    """The firmware build's name (hello's ``firmware`` field): "twr-" and its commit."""
    return ffi.string(lib.twr_firmware_version()).decode()


class Mahony:
    """The firmware's filter (``twr_mahony_t``): the paper's, single precision."""

    def __init__(self, kp: float, ki: float) -> None:
        self._f = ffi.new("twr_mahony_t *")
        lib.twr_mahony_init(self._f, kp, ki)
        self._g, self._a, self._rpy = ffi.new("float[3]"), ffi.new("float[3]"), ffi.new("float[3]")

    @property
    def kp(self) -> float:
        return self._f.kp

    @kp.setter
    def kp(self, value: float) -> None:
        self._f.kp = value

    @property
    def q(self) -> np.ndarray:
        return np.array(list(self._f.q), float)

    @q.setter
    def q(self, q) -> None:
        lib.twr_mahony_set_q(self._f, ffi.new("float[4]", [float(v) for v in q]))

    def reset_bias(self) -> None:
        lib.twr_mahony_reset_bias(self._f)

    def update(self, gyro, accel, dt: float) -> None:
        self._g[0:3] = [float(v) for v in gyro]
        self._a[0:3] = [float(v) for v in accel]
        lib.twr_mahony_update(self._f, self._g, self._a, dt)

    @property
    def euler(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) [rad], intrinsic z-y-x."""
        lib.twr_mahony_euler(self._f, self._rpy)
        return self._rpy[0], self._rpy[1], self._rpy[2]


class Triad:
    """One triad of the error model as the firmware holds it (``twr_triad_t``)."""

    def __init__(self, cal: TriadCalibration) -> None:
        self._t = ffi.new("twr_triad_t *")
        m = cal.misalignment
        lib.twr_triad_set(self._t, ffi.new("float[3]", list(cal.scale)), ffi.new(f"float[{len(m)}]", list(m)),
                          len(m), ffi.new("float[3]", list(cal.bias)))
        self._in, self._out = ffi.new("float[3]"), ffi.new("float[3]")

    def apply(self, raw) -> np.ndarray:
        """T K (raw − b)."""
        self._in[0:3] = [float(v) for v in raw]
        lib.twr_triad_apply(self._t, self._in, self._out)
        return np.array(list(self._out), float)

    def scale(self, raw) -> np.ndarray:
        """T K raw (the zero-rate output already taken off)."""
        self._in[0:3] = [float(v) for v in raw]
        lib.twr_triad_scale(self._t, self._in, self._out)
        return np.array(list(self._out), float)


def _us(t_s: float) -> int:
    """The board's microsecond counter at device time ``t_s`` (uint32, wrapping)."""
    return int(round(t_s * 1e6)) & 0xFFFFFFFF


class Streams:
    """The firmware's stream scheduler (``twr_streams_t``), by message name."""

    def __init__(self) -> None:
        from twr.link.catalog import BY_ID, CATALOG

        self._s = ffi.new("twr_streams_t *")
        lib.twr_streams_init(self._s)
        self._ids = ffi.new("uint8_t[]", lib.TWR_STREAMS_MAX)
        self._by_id, self._catalog = BY_ID, CATALOG

    def set_rate(self, name: str, hz: float, t_s: float) -> None:
        if lib.twr_streams_set_rate(self._s, self._catalog[name].msg_id, hz, _us(t_s)):
            raise ValueError(f"{name} at {hz} Hz: a rate is 0..1000 Hz, and {lib.TWR_STREAMS_MAX} "
                             "streams at most")

    @property
    def rates(self) -> dict[str, float]:
        s = self._s
        return {self._by_id[s.id[i]].name: lib.twr_streams_rate(s, s.id[i]) for i in range(s.count)}

    def due(self, t_s: float) -> list[str]:
        n = lib.twr_streams_due(self._s, _us(t_s), self._ids, lib.TWR_STREAMS_MAX)
        return [self._by_id[self._ids[i]].name for i in range(n)]


class Watchdog:
    """The firmware's command watchdog (``twr_watchdog_t``)."""

    def __init__(self, timeout_s: float) -> None:
        self._w = ffi.new("twr_watchdog_t *")
        lib.twr_watchdog_init(self._w, min(int(round(timeout_s * 1e6)), 0xFFFFFFFF))

    def feed(self, t_s: float) -> None:
        lib.twr_watchdog_feed(self._w, _us(t_s))

    def expired(self, t_s: float) -> bool:
        return bool(lib.twr_watchdog_expired(self._w, _us(t_s)))

    def disarm(self) -> None:
        lib.twr_watchdog_disarm(self._w)
