"""A guided calibration on a live device, called with arguments (``twr calibrate live``).

The device is put in calibration mode (``set_mode calibrate``); a :class:`PoseDetector`
says when a pose is captured ("captured 7/18") and when to turn to a new one; the model
is fitted when enough poses are in and, with ``upload``, sent (``set_calibration``) and
checked: the attitude the device then reports must agree with the calibrated tilt the PC
computes from the raw data.  Every wait has the deadline ``timeout_s``; a device that
goes away ends the session with one line.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
from twr.link.session import Session

from twr.errors import UserError
from twr.files import atomic_write

from . import multipos
from .firmware import set_calibration_fields
from .inputs import Recording
from .model import ImuCalibration
from .mpu9250 import accel_si_per_count, gyro_si_per_count
from .poses import PoseDetector

VERIFY_TOLERANCE_DEG = 0.5
LAST_POSE_HOLD_S = 1.0   # the last pose closes the last motion
VERIFY_S = 4.0           # device time watched after the upload


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class LiveResult:
    calibration: ImuCalibration
    verified_error_deg: float | None  # after an upload: device attitude vs calibrated tilt


class _Deadline:
    def __init__(self, seconds: float, what: Callable[[], str]) -> None:
        self.end = time.monotonic() + seconds
        self.seconds, self.what = seconds, what

    def check(self) -> None:
        if time.monotonic() > self.end:
            raise UserError(f"after {self.seconds:g} s (--timeout): {self.what()}")


def calibrate_live(port: str, out: Path, *, poses: int = 18, baud: int = 115200,
                   upload: bool = False, timeout_s: float = 600.0,
                   say: Callable[[str], None] = _say) -> LiveResult:
    """Guide ``poses`` still poses on the device at ``port``, fit, write ``out`` (JSON);
    with ``upload`` send it and verify the device's attitude.  Raises UserError with one
    line when the device goes away or ``timeout_s`` passes without what is needed."""
    with Session(port, baud=baud, reconnect=False) as s:
        hello = s.open()
        say(f"{hello['robot']} on {port}: calibration mode")
        ack = s.command("set_mode", {"mode": "calibrate"})
        if ack["status"] != "ok":
            raise UserError(f"the device refused calibration mode ({ack['status']})")
        det = PoseDetector()
        rows: list[tuple] = []
        fs_range = None
        deadline = _Deadline(timeout_s, lambda: (
            f"no imu_raw from {port}" if not rows else
            f"only {det.poses} of {poses} poses; hold each pose still for 2 s, then turn it to a new one"))
        say("hold it still on a flat surface…")
        while det.poses < poses:
            deadline.check()
            for m, dev in _messages(s, port):
                if m.name != "imu_raw":
                    continue
                f = m.fields
                fs_range = (f["accel_fs_g"], f["gyro_fs_dps"])
                t = dev / 1e6
                rows.append((t, f["ax"], f["ay"], f["az"], f["gx"], f["gy"], f["gz"]))
                pose = det.feed(t, (f["ax"], f["ay"], f["az"]))
                if pose is not None:
                    note = "" if pose.new else " (an orientation already captured)"
                    say(f"captured {pose.index}/{poses}{note}"
                        + (", now turn it to a new face" if pose.index < poses else ""))
                    if pose.index >= poses:
                        break
        end = rows[-1][0] + LAST_POSE_HOLD_S
        while rows[-1][0] < end:
            deadline.check()
            for m, dev in _messages(s, port):
                if m.name == "imu_raw":
                    f = m.fields
                    rows.append((dev / 1e6, f["ax"], f["ay"], f["az"], f["gx"], f["gy"], f["gz"]))
        a = np.array(rows, float)
        ka, kg = accel_si_per_count(fs_range[0]), gyro_si_per_count(fs_range[1])
        rec = Recording(a[:, 0] - a[0, 0], a[:, 1:4] * ka, a[:, 4:7] * kg,
                        {"port": port, "format": "live", "accel_fs_g": fs_range[0],
                         "gyro_fs_dps": fs_range[1]})
        say(f"fitting {len(rec.t)} samples…")
        cal = multipos.calibrate(rec.t, rec.acc, rec.gyr, progress=say)
        cal = replace(cal, source=rec.source)
        atomic_write(Path(out), cal.to_json().encode())
        err = _upload_and_verify(s, port, cal, deadline, say) if upload else None
    return LiveResult(cal, err)


def _messages(s: Session, port: str):
    """(message, device µs) of the next chunk; UserError when the device has gone."""
    chunk = s.poll(0.05)
    if s.ended:
        raise UserError(f"{port}: {s.ended}; the calibration was not finished")
    return zip(chunk.messages, chunk.device_us) if chunk else ()


def _upload_and_verify(s: Session, port: str, cal: ImuCalibration, deadline: _Deadline,
                       say: Callable[[str], None]) -> float:
    ack = s.command("set_calibration", set_calibration_fields(cal))
    if ack["status"] != "ok":
        raise UserError(f"the device refused the calibration ({ack['status']})")
    say("uploaded; checking what the device now reports (hold it still)…")
    raw, att = [], []
    t_end = None
    deadline.what = lambda: f"{port} sent {len(raw)} imu_raw and {len(att)} attitude in the check"
    while t_end is None or (raw and raw[-1][0] < t_end):
        deadline.check()
        for m, dev in _messages(s, port):
            if t_end is None:
                t_end = dev / 1e6 + VERIFY_S
            if m.name == "imu_raw":
                f = m.fields
                raw.append((dev / 1e6, f["ax"], f["ay"], f["az"], f["accel_fs_g"]))
            elif m.name == "attitude" and dev / 1e6 > t_end - 1.0:
                att.append((m.fields["roll"], m.fields["pitch"]))
    if not att:
        raise UserError(f"{port} sent no attitude in the {VERIFY_S:g} s after the upload; the upload "
                        "cannot be verified (does the firmware stream attitude?)")
    r = np.array(raw, float)
    last = r[r[:, 0] > t_end - 1.0]
    acc = cal.accel.apply(last[:, 1:4] * accel_si_per_count(int(last[0, 4]))).mean(axis=0)
    att = np.array(att)
    # compare where gravity points, not Euler angles: near ±90° pitch roll is undefined
    r, p = att[:, 0], att[:, 1]
    up = np.column_stack([-np.sin(p), np.sin(r) * np.cos(p), np.cos(r) * np.cos(p)])
    cos = np.clip(up @ (acc / np.linalg.norm(acc)), -1.0, 1.0)
    err = math.degrees(float(np.arccos(cos).mean()))
    if err > VERIFY_TOLERANCE_DEG:
        raise UserError(f"after the upload the device's attitude differs from the calibrated tilt "
                        f"by {err:.2f}°; it may not have applied the calibration")
    return err
