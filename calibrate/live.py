"""``twr calibrate live``: a guided calibration session on a live device.

The device is put in calibration mode (``set_mode calibrate``); the PC watches the
accelerometer, says when a pose is captured ("captured 7/18") and when to turn to a new
one, fits when enough poses are in, and with ``--upload`` sends the model
(``set_calibration``) and checks that the attitude the device then reports agrees with
the calibrated tilt the PC computes from the raw data.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque

import numpy as np

from link.files import atomic_write
from link.errors import UserError
from link.session import Session

from . import multipos
from .inputs import Recording
from .mpu9250 import accel_si_per_count, gyro_si_per_count
from .static import distinct_directions

STILL_S = 2.0            # a pose counts once held this long
WINDOW = 50              # samples in the stillness window
VERIFY_TOLERANCE_DEG = 0.5


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_live(args) -> int:
    from dataclasses import replace

    from .cli import set_calibration_fields

    with Session(args.port, baud=args.baud) as s:
        hello = s.open()
        _say(f"{hello['robot']} on {args.port}: calibration mode")
        ack = s.command("set_mode", {"mode": "calibrate"})
        if ack["status"] != "ok":
            raise UserError(f"the device refused calibration mode ({ack['status']})")
        rows, fs_range = [], None
        window: deque = deque(maxlen=WINDOW)
        floor, poses, still_since, captured_dirs, counted = None, 0, None, [], False
        deadline = time.monotonic() + args.timeout
        _say("hold it still on a flat surface…")
        while poses < args.poses:
            if time.monotonic() > deadline:
                raise UserError(f"only {poses} of {args.poses} poses after {args.timeout:g} s; "
                                "hold each pose still for 2 s, then turn to a new one")
            chunk = s.poll(0.05)
            if s.ended:
                raise UserError(f"{args.port}: {s.ended}")
            if chunk is None:
                continue
            for m, dev in zip(chunk.messages, chunk.device_us):
                if m.name != "imu_raw":
                    continue
                f = m.fields
                fs_range = (f["accel_fs_g"], f["gyro_fs_dps"])
                rows.append((dev / 1e6, f["ax"], f["ay"], f["az"], f["gx"], f["gy"], f["gz"]))
                t = dev / 1e6
                window.append((f["ax"], f["ay"], f["az"]))
                if len(window) < WINDOW:
                    continue
                w = np.array(window, float)
                var = float(w.var(axis=0).sum())
                if floor is None and len(rows) >= 2 * WINDOW:
                    floor = var
                still = floor is not None and var < 8 * max(floor, 1.0)
                if still:
                    if still_since is None:
                        still_since, counted = t, False
                    if t - still_since >= STILL_S and not counted:
                        counted = True
                        d = w.mean(axis=0)
                        new = distinct_directions(np.array(captured_dirs + [d])) > len(captured_dirs)
                        captured_dirs.append(d)
                        poses += 1
                        note = "" if new else " (an orientation already captured)"
                        _say(f"captured {poses}/{args.poses}{note}"
                             + (", now turn it to a new face" if poses < args.poses else ""))
                else:
                    still_since = None
        # hold the last pose a little longer: it closes the last motion
        end = rows[-1][0] + 1.0
        while rows[-1][0] < end:
            chunk = s.poll(0.05)
            for m, dev in zip(chunk.messages if chunk else (), chunk.device_us if chunk else ()):
                if m.name == "imu_raw":
                    f = m.fields
                    rows.append((dev / 1e6, f["ax"], f["ay"], f["az"], f["gx"], f["gy"], f["gz"]))
        a = np.array(rows, float)
        ka, kg = accel_si_per_count(fs_range[0]), gyro_si_per_count(fs_range[1])
        rec = Recording(a[:, 0] - a[0, 0], a[:, 1:4] * ka, a[:, 4:7] * kg,
                        {"port": args.port, "format": "live", "accel_fs_g": fs_range[0],
                         "gyro_fs_dps": fs_range[1]})
        _say(f"fitting {len(rec.t)} samples…")
        cal = multipos.calibrate(rec.t, rec.acc, rec.gyr, progress=_say)
        cal = replace(cal, source=rec.source)
        atomic_write(args.out, cal.to_json().encode())
        q = cal.quality
        print(f"calibrated on {len(q['static_intervals'])} poses: |g| error RMS "
              f"{q['g_error_rms_before_mps2']:.4f} -> {q['g_error_rms_after_mps2']:.5f} m/s²; "
              f"written to {args.out}")
        if args.upload:
            _upload_and_verify(s, cal, set_calibration_fields(cal))
    return 0


def _upload_and_verify(s: Session, cal, fields: dict) -> None:
    ack = s.command("set_calibration", fields)
    if ack["status"] != "ok":
        raise UserError(f"the device refused the calibration ({ack['status']})")
    _say("uploaded; checking what the device now reports (hold it still)…")
    raw, att = [], []
    t_end = None
    while t_end is None or (raw and raw[-1][0] < t_end):
        chunk = s.poll(0.05)
        if chunk is None:
            continue
        for m, dev in zip(chunk.messages, chunk.device_us):
            if t_end is None:
                t_end = dev / 1e6 + 4.0
            if m.name == "imu_raw":
                f = m.fields
                raw.append((dev / 1e6, f["ax"], f["ay"], f["az"], f["accel_fs_g"]))
            elif m.name == "attitude" and dev / 1e6 > t_end - 1.0:
                att.append((m.fields["roll"], m.fields["pitch"]))
    r = np.array(raw, float)
    last = r[r[:, 0] > t_end - 1.0]
    acc = cal.accel.apply(last[:, 1:4] * accel_si_per_count(int(last[0, 4]))).mean(axis=0)
    roll = math.atan2(acc[1], acc[2])
    pitch = math.atan2(-acc[0], math.hypot(acc[1], acc[2]))
    att = np.array(att)

    def wrapped(a):
        return np.abs(np.angle(np.exp(1j * a)))

    err = math.degrees(max(wrapped(roll - att[:, 0]).mean(), wrapped(pitch - att[:, 1]).mean()))
    if err > VERIFY_TOLERANCE_DEG:
        raise UserError(f"after the upload the device's attitude differs from the calibrated tilt "
                        f"by {err:.2f}°; it may not have applied the calibration")
    print(f"uploaded and verified: the device's roll/pitch agree with the calibrated tilt "
          f"within {err:.3f}°")
