"""Device time to host time.

The device stamps every frame with a u32 microsecond clock that wraps every 71.6 min and
restarts at a reset.  :class:`DeviceClock` unwraps it, detects resets, and maps device
time to host time (ns since the epoch) with an offset and a drift fitted to ping/pong
round trips: the device's pong is sent between the ping's departure and the pong's
arrival, so the midpoint of the two host times is an estimate of the host time at the
pong's device stamp, good to half the round trip.  Until pongs arrive the arrival times
bound the offset from above (a frame arrives after it was stamped): their lower envelope
is used.
"""

from __future__ import annotations

from collections import deque

import numpy as np

WRAP_US = 1 << 32
RESET_JUMP_US = 1_000_000  # time going back by more than this (and not a wrap) is a reset
# a wrap is a step from near 2^32 to near 0 that moves forward by at most this much: the
# slowest stream's period with room for lost frames (the heartbeat is 1 Hz).  A longer
# forward step cannot be told from a reset, and a reset it most likely is: a robot that
# reboots after 35.8 min of uptime jumps from 2.1e9 back to 0.
WRAP_GAP_US = 5_000_000
SYNC_BUCKET_US = 1_000_000  # of the pongs in each second of device time keep the fastest
SYNC_WINDOW = 300           # seconds (buckets) kept for the offset and drift fit
MIN_DRIFT_SPAN_US = 2_000_000  # device time the pairs must span before drift is fitted


class DeviceClock:
    def __init__(self) -> None:
        self.resets = 0
        self._last_raw: int | None = None
        self._base = 0  # added to raw stamps: wraps so far, in us
        self._pairs: deque = deque(maxlen=SYNC_WINDOW)  # [device_us, host_mid_ns, rtt_ns]
        self._arrival_offset: float | None = None  # min over arrivals of host_ns - device_ns
        self.offset_ns = 0.0
        self.drift = 0.0  # host seconds per device second, minus 1

    # ------------------------------------------------------------- device time
    def unwrap(self, t_us: int) -> int:
        """Device time [us] since the last reset, unwrapped from the u32 stamp."""
        last = self._last_raw
        if last is not None and t_us < last:
            if t_us + WRAP_US - last <= WRAP_GAP_US:
                self._base += WRAP_US
            elif last - t_us > RESET_JUMP_US:
                self.reset()
        self._last_raw = t_us
        return self._base + t_us

    def reset(self) -> None:
        """The device restarted (time jumped back, or a new ``hello``): forget the fit."""
        if self._last_raw is not None:
            self.resets += 1
        self._last_raw = None
        self._base = 0
        self.forget_fit()

    def forget_fit(self) -> None:
        """The link reconnected: the device may have reset or drifted unseen, so the offset
        and drift are fitted anew (the unwrapping goes on: a reset still shows as one)."""
        self._pairs.clear()
        self._arrival_offset = None

    # ------------------------------------------------------------- observations
    def arrival(self, device_us: int, host_ns: int) -> None:
        off = host_ns - device_us * 1000.0
        if self._arrival_offset is None or off < self._arrival_offset:
            self._arrival_offset = off
            if not self._pairs:
                self.offset_ns, self.drift = off, 0.0

    def pong(self, device_us: int, sent_ns: int, received_ns: int) -> None:
        pair = [device_us, (sent_ns + received_ns) / 2, received_ns - sent_ns]
        last = self._pairs[-1] if self._pairs else None
        if last is not None and last[0] // SYNC_BUCKET_US == device_us // SYNC_BUCKET_US:
            if pair[2] < last[2]:  # the quickest round trip of the second bounds best
                self._pairs[-1] = pair
        else:
            self._pairs.append(pair)
        self._fit()

    def _fit(self) -> None:
        dev = np.array([p[0] for p in self._pairs], float)
        mid = np.array([p[1] for p in self._pairs], float)
        rtt = np.array([p[2] for p in self._pairs], float)
        good = rtt <= np.median(rtt)  # slow round trips (queued pongs) only add noise
        dev, mid = dev[good], mid[good]
        if dev.max() - dev.min() >= MIN_DRIFT_SPAN_US and len(dev) >= 3:
            t0, m0 = dev.mean(), mid.mean()  # centred: host times are ~1.7e18 ns
            slope, icept = np.polyfit((dev - t0) * 1000.0, mid - m0, 1)
            self.drift = slope - 1.0
            self.offset_ns = m0 + icept - slope * t0 * 1000.0
        else:
            self.drift = 0.0
            self.offset_ns = float(np.median(mid - dev * 1000.0))

    # ------------------------------------------------------------- mapping
    def to_host_ns(self, device_us: int) -> int:
        """Host time [ns since the epoch] at device time ``device_us`` (unwrapped)."""
        return int(self.offset_ns + device_us * 1000.0 * (1.0 + self.drift))

    def to_device_s(self, host_ns: int) -> float | None:
        """Device time [s, unwrapped] at host time ``host_ns`` through the same fit, for a
        record the host makes (the link's stats) on the device's time base; None before
        any frame gave the fit a point."""
        if not self._pairs and self._arrival_offset is None:
            return None
        return (host_ns - self.offset_ns) / (1.0 + self.drift) / 1e9

    @property
    def synced(self) -> bool:
        return bool(self._pairs)
