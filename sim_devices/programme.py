"""The IMU-calibration programme: a person turning the device through static orientations.

Like a hand-held session for imu_tk-style calibration: a long still period first, then
static poses held a few seconds each (the six faces and tilted poses, in random order,
each a few degrees off), joined by rotations about a fixed axis with a minimum-jerk angle
profile, so the rate starts and ends at zero as a hand's does.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from twr.models.constants import G as GRAVITY  # standard gravity [m/s²]


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def _rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix sensor -> earth of a w-first quaternion."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class CalibrationProgramme:
    def __init__(self, rng: np.random.Generator, start: float = 0.0, poses: int = 18,
                 initial_still_s: float = 30.0, still_s: tuple = (3.0, 5.0),
                 move_s: tuple = (1.5, 3.0), error_deg: float = 6.0) -> None:
        faces = [(1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1),
                 tuple(_axis_angle(np.array([1.0, 0, 0]), math.pi / 2)),
                 tuple(_axis_angle(np.array([1.0, 0, 0]), -math.pi / 2)),
                 tuple(_axis_angle(np.array([0, 1.0, 0]), math.pi / 2)),
                 tuple(_axis_angle(np.array([0, 1.0, 0]), -math.pi / 2))]
        targets = [np.array(f, float) for f in faces]
        while len(targets) < poses:  # tilted poses fill the sphere
            targets.append(_axis_angle(rng.normal(size=3), rng.uniform(0.4, 2.6)))
        order = rng.permutation(len(targets))[:poses]
        q = np.array([1.0, 0.0, 0.0, 0.0])
        t = start
        self.segments = [("still", t, t + initial_still_s, q, q)]
        t += initial_still_s
        for i in order:
            err = _axis_angle(rng.normal(size=3), math.radians(rng.uniform(0, error_deg)))
            nq = _qmul(targets[i], err)
            nq /= np.linalg.norm(nq)
            dur = rng.uniform(*move_s)
            self.segments.append(("move", t, t + dur, q, nq))
            t += dur
            hold = rng.uniform(*still_s)
            self.segments.append(("still", t, t + hold, nq, nq))
            t += hold
            q = nq
        self.end = t
        self._t1 = [seg[2] for seg in self.segments]
        self._still: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # truth of a held pose

    def done(self, t: float) -> bool:
        return t >= self.end

    def hold(self, t: float) -> None:
        """Told to hold it still (after the upload): the person finishes the turn under way
        at ``t`` and keeps that pose; the programme ends there."""
        i = self._segment(t)
        self.segments = self.segments[:i + 1]
        self._t1 = self._t1[:i + 1]
        self.end = min(self.end, self._t1[-1])

    def _segment(self, t: float) -> int:
        return min(bisect_right(self._t1, t), len(self.segments) - 1)

    def orientation(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(quaternion sensor->earth, body rate [rad/s]) at time t."""
        kind, t0, t1, qa, qb = self.segments[self._segment(t)]
        if kind == "still" or t >= t1:
            return qb, np.zeros(3)
        rel = _qmul(np.array([qa[0], -qa[1], -qa[2], -qa[3]]), qb)
        if rel[0] < 0:
            rel = -rel
        angle = 2 * math.acos(min(1.0, rel[0]))
        axis = rel[1:] / (np.linalg.norm(rel[1:]) or 1.0)
        dur = t1 - t0
        s = (t - t0) / dur
        shape = s * s * s * (10 - 15 * s + 6 * s * s)  # minimum jerk: 0 → 1, zero rate at ends
        rate = 30 * s * s * (1 - s) * (1 - s) / dur
        return _qmul(qa, _axis_angle(axis, angle * shape)), axis * angle * rate

    def truth(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(body rate [rad/s], specific force in the sensor frame [m/s²])."""
        i = self._segment(t)
        kind, _, t1, _, qb = self.segments[i]
        if kind == "still" or t >= t1:
            if i not in self._still:
                self._still[i] = (np.zeros(3), _rot(qb).T @ np.array([0.0, 0.0, GRAVITY]))
            omega, force = self._still[i]
            return omega.copy(), force.copy()
        q, omega = self.orientation(t)
        return omega, _rot(q).T @ np.array([0.0, 0.0, GRAVITY])

    def as_dict(self) -> list:
        return [{"kind": k, "t0": t0, "t1": t1, "q": [float(v) for v in qb]}
                for k, t0, t1, _, qb in self.segments]
