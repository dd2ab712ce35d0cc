"""Six faces and three turns (Ferraris, Grimaldi & Parvis 1995), for users with a jig.

The six faces (each axis up, then down) give the accelerometer in closed form:
``raw = S·f + b`` with ``b_i`` the mean of axis i's readings up and down and the columns
of ``S`` the half-differences of opposite faces over g.  A full turn about each axis gives the
gyroscope: the integral of the bias-free rate over turn i is ``S_g · (±2π e_i)``.
``S⁻¹`` is split into a rotation (the jig's frame, dropped) and the upper-triangular
``T K`` of the imu_tk model, and the gyroscope is expressed in the accelerometer's frame,
so the result has the same form as the multi-position one.

Sections come from a list (imucal's ``{"x_p": {"start", "end"}, …}`` in samples) or are
found in the data: static intervals whose gravity is within 25° of an axis, and motions
whose integrated rate is a turn of 360° ± 20 % about one axis.
"""

from __future__ import annotations

import math

import numpy as np

from twr.common.errors import UserError
from twr.models.constants import G

from .model import ImuCalibration, TriadCalibration
from .multipos import angle_deg, check_inputs, propagate
from .static import detect

FACES = ("x_p", "x_a", "y_p", "y_a", "z_p", "z_a")
TURNS = ("x_rot", "y_rot", "z_rot")
FACE_COS = math.cos(math.radians(25))
TURN_TOLERANCE = 0.2


def find_sections(t: np.ndarray, acc: np.ndarray, gyr: np.ndarray) -> dict[str, tuple[int, int]]:
    """Face and turn sections found in the data (see the module docstring)."""
    intervals = detect(t, acc, 5.0)
    faces: dict[str, tuple[int, int]] = {}
    for iv in intervals:
        m = acc[iv.start:iv.stop].mean(axis=0)
        u = m / np.linalg.norm(m)
        axis = int(np.argmax(np.abs(u)))
        if abs(u[axis]) >= FACE_COS:
            name = "xyz"[axis] + ("_p" if u[axis] > 0 else "_a")
            if name not in faces or len(iv) > faces[name][1] - faces[name][0]:
                faces[name] = (iv.start, iv.stop)
    missing = [f for f in FACES if f not in faces]
    if missing:
        raise UserError(f"no still period with {', '.join(missing)} up/down was found; the six-face "
                        "method needs every axis up and down once (or use --method multipos)")
    bias = np.mean([gyr[a:b].mean(axis=0) for a, b in faces.values()], axis=0)
    noise = np.mean([gyr[a:b].std(axis=0) for a, b in faces.values()], axis=0)
    turns: dict[str, tuple[int, int]] = {}
    for a, b in zip(intervals, intervals[1:]):
        s, e = a.stop, b.start
        r = ((gyr[s:e] - bias) * np.diff(t[s - 1:e])[:, None]).sum(axis=0)
        axis = int(np.argmax(np.abs(r)))
        turn = abs(r[axis])
        if abs(turn - 2 * math.pi) < TURN_TOLERANCE * 2 * math.pi and \
                np.linalg.norm(np.delete(r, axis)) < 0.3 * turn:
            # the turn itself: where the rate about that axis stands out of the noise
            # (picking the IMU up and putting it down again tilt it about the others)
            w = np.abs(gyr[s:e, axis] - bias[axis])
            fast = np.flatnonzero(w > max(6 * noise[axis], 0.01 * w.max()))
            name = "xyz"[axis] + "_rot"
            turns.setdefault(name, (s + int(fast[0]), s + int(fast[-1]) + 1))
    missing = [r for r in TURNS if r not in turns]
    if missing:
        raise UserError(f"no full turn found for {', '.join(missing)}; turn the IMU 360° about "
                        "each axis between two still periods (or use --method multipos)")
    return {**faces, **turns}


def sections_from_list(doc: dict, n: int) -> dict[str, tuple[int, int]]:
    try:
        out = {k: (int(v["start"]), int(v["end"])) for k, v in doc.items()}
    except (TypeError, KeyError, ValueError):
        raise UserError("the section list must map names (x_p … z_a, x_rot …) to "
                        '{"start": sample, "end": sample}') from None
    missing = [k for k in (*FACES, *TURNS) if k not in out]
    if missing:
        raise UserError(f"the section list lacks {', '.join(missing)}")
    for k, (a, b) in out.items():
        if not 0 <= a < b <= n:
            raise UserError(f"section {k} ({a}…{b}) lies outside the {n} samples of the recording")
    return out


def calibrate(t: np.ndarray, acc: np.ndarray, gyr: np.ndarray, gravity: float = G,
              sections: dict[str, tuple[int, int]] | None = None) -> ImuCalibration:
    """Ferraris calibration: ``t`` (N,) s, ``acc`` (N, 3) m/s², ``gyr`` (N, 3) rad/s, nominal."""
    check_inputs(t, acc, gyr, gravity)
    found = sections is None
    sec = find_sections(t, acc, gyr) if found else sections
    face = {k: acc[a:b].mean(axis=0) for k, (a, b) in sec.items() if k in FACES}
    # offset of axis i: the mean of its readings with i up and i down (Ferraris eq. 20);
    # the other faces' readings of axis i hold cross-axis terms, not only offset
    b_a = np.array([(face[f"{c}_p"][i] + face[f"{c}_a"][i]) / 2 for i, c in enumerate("xyz")])
    S_a = np.column_stack([(face[f"{c}_p"] - face[f"{c}_a"]) / (2 * gravity) for c in "xyz"])
    Q, U = np.linalg.qr(np.linalg.inv(S_a))
    signs = np.sign(np.diag(U))
    Q, U = Q * signs, (U.T * signs).T  # positive scales: Q U unchanged
    k_a = np.diag(U).copy()
    T_a = U / k_a
    accel = TriadCalibration(tuple(k_a), (-T_a[0, 1], T_a[0, 2], -T_a[1, 2]), tuple(b_a), "m/s^2")

    b_g = np.mean([gyr[a:b].mean(axis=0) for k, (a, b) in sec.items() if k in FACES], axis=0)
    cols = []
    for c in "xyz":
        a, b = sec[f"{c}_rot"]
        r = ((gyr[a:b] - b_g) * np.gradient(t[a:b])[:, None]).sum(axis=0)
        cols.append(r / (2 * math.pi * np.sign(r["xyz".index(c)])))
    S_g = np.column_stack(cols)
    M_g = Q.T @ np.linalg.inv(S_g)
    k_g = np.diag(M_g).copy()
    T_g = M_g / k_g
    gyro = TriadCalibration(tuple(k_g), (-T_g[0, 1], T_g[0, 2], T_g[1, 0], -T_g[1, 2], -T_g[2, 0],
                                         T_g[2, 1]), tuple(b_g), "rad/s")

    # evidence, as for the multi-position method
    names = list(FACES)
    means = np.array([face[k] for k in names])
    before = np.linalg.norm(means, axis=1) - gravity
    after = np.linalg.norm(accel.apply(means), axis=1) - gravity
    statics = sorted((sec[k] for k in FACES), key=lambda ab: ab[0])
    segs = [(a[1] - 1, b[0]) for a, b in zip(statics, statics[1:])]
    m_raw = np.array([acc[a:b].mean(axis=0) for a, b in statics])
    m_cal = accel.apply(m_raw)
    dir_before = angle_deg(propagate(t, gyr, segs, m_raw[:-1]), m_raw[1:])
    dir_after = angle_deg(propagate(t, gyro.apply(gyr), segs, m_cal[:-1]), m_cal[1:])
    quality = {
        "sections": {k: [int(a), int(b)] for k, (a, b) in sec.items()},
        "sections_found_in_data": found,
        "faces": {k: {"g_error_before_mps2": float(b), "g_error_after_mps2": float(a)}
                  for k, b, a in zip(names, before, after)},
        "g_error_rms_before_mps2": float(np.sqrt(np.mean(before ** 2))),
        "g_error_rms_after_mps2": float(np.sqrt(np.mean(after ** 2))),
        "motions": [{"from_s": float(t[a] - t[0]), "to_s": float(t[b] - t[0]),
                     "gravity_direction_error_before_deg": float(eb),
                     "gravity_direction_error_after_deg": float(ea)}
                    for (a, b), eb, ea in zip(segs, dir_before, dir_after)],
        "gravity_direction_rms_before_deg": float(np.sqrt(np.mean(dir_before ** 2))),
        "gravity_direction_rms_after_deg": float(np.sqrt(np.mean(dir_after ** 2))),
    }
    return ImuCalibration(accel, gyro, "six faces and three turns (Ferraris et al. 1995)",
                          gravity, quality)
