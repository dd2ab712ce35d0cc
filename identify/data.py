"""Motor-rig recordings in, checked, and cut into the segments the fits use.

A recording is ``t`` [s], ``duty`` (−1…1), ``current`` [A], ``count`` (encoder) and,
when known, the terminal ``voltage`` [V] (a ``voltage`` CSV column, or duty × the
``supply_v`` an MCAP log's ``motor_sample`` carries).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.common.errors import UserError
from twr.models.constants import COUNTS_PER_REV

STEADY_SKIP_S = 0.5      # after a duty change, at least 7 mechanical time constants
MIN_STEADY_S = 0.6       # of settled data per steady segment
ACCEL_WINDOW_S = 0.6     # acceleration stage fitted after a 0 -> duty step
COAST_WINDOW_S = 0.6
REST_RAD_S = 0.05


@dataclass
class MotorRecording:
    """A motor rig's run: time [s], duty (−1…1), current [A], encoder count, voltage [V]
    when measured, counts per output revolution."""

    t: np.ndarray
    duty: np.ndarray
    current: np.ndarray
    count: np.ndarray
    voltage: np.ndarray | None
    cpr: int
    source: dict = field(default_factory=dict)

    @property
    def angle(self) -> np.ndarray:
        """Output-shaft angle [rad]."""
        return self.count * (2 * math.pi / self.cpr)

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t)))


Recording = MotorRecording  # the name earlier versions exported



@dataclass(frozen=True)
class Run:
    """Samples ``start`` … ``stop − 1`` at one constant duty."""

    start: int
    stop: int
    duty: float


def read(path: Path, cpr: int = COUNTS_PER_REV, reverse: bool = False) -> Recording:
    from twr.link.mcaplog import read_message

    from twr.common.files import is_mcap

    path = Path(path)
    if is_mcap(path):
        docs, meta = read_message(path, "motor_sample", "log a motor rig "
                                                        "(`twr identify run PORT --out DIR` does it for you)")
        a = np.array([(d["t_us"] / 1e6, d["duty"], d["current"], d["count"], d["supply_v"])
                      for d in docs], float)
        src = {"file": str(path), "format": "mcap"}
        if meta.get("protocol"):  # a log of `twr identify run`: the schedule it drove
            src["protocol"] = meta["protocol"]
        rec = Recording(a[:, 0] - a[0, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 1] * a[:, 4], cpr, src)
    else:
        rec = _read_csv(path, cpr)
    if reverse:
        rec = reverse_encoder(rec)
    check(rec, path)
    return rec


def _read_csv(path: Path, cpr: int) -> Recording:
    try:
        return _parse_csv(path, cpr)
    except UnicodeDecodeError:
        raise UserError(f"{path} is neither an MCAP log nor a text CSV (bytes that are not "
                        "UTF-8 text)") from None


def _parse_csv(path: Path, cpr: int) -> Recording:
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except (StopIteration, UnicodeDecodeError):
            raise UserError(f"{path} is neither an MCAP log nor a CSV with a header") from None
        need = ["t", "duty", "current", "count"]
        if set(EXPORT_COLUMNS) <= set(header):  # `twr export`'s motor_sample.csv
            return _parse_export(path, header, reader, cpr)
        if header[:4] != need:
            raise UserError(f"{path}: the header is {','.join(header) or 'empty'}; a CSV needs "
                            "t,duty,current,count (s, -1..1, A, counts) and optionally voltage, or "
                            "the motor_sample.csv of `twr export`")
        has_v = len(header) > 4 and header[4] == "voltage"
        width = 5 if has_v else 4
        rows = []
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) < width:
                raise UserError(f"{path}: line {line} has {len(row)} of {width} columns; the file "
                                "is truncated or damaged there")
            try:
                rows.append([float(x) for x in row[:width]])
            except ValueError:
                raise UserError(f"{path}: line {line} is not numeric") from None
    if len(rows) < 50:
        raise UserError(f"{path}: only {len(rows)} samples; record the whole protocol")
    a = np.array(rows)
    return Recording(a[:, 0] - a[0, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4] if has_v else None, cpr,
                     {"file": str(path), "format": "csv"})


# the motor_sample CSV `twr export` writes
EXPORT_COLUMNS = ("device_time_s", "duty", "current", "count", "supply_v")


def _parse_export(path: Path, header: list[str], reader, cpr: int) -> Recording:
    """A motor_sample CSV of `twr export`: t from device_time_s, the applied voltage as the
    duty times the supply, as from the log itself."""
    from twr.link.csvexport import read_columns

    a = read_columns(path, header, reader, EXPORT_COLUMNS)
    if len(a) < 50:
        raise UserError(f"{path}: only {len(a)} samples; record the whole protocol")
    return Recording(a[:, 0] - a[0, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 1] * a[:, 4], cpr,
                     {"file": str(path), "format": "twr export csv"})


def check(rec: Recording, path) -> None:
    cols = [rec.t, rec.duty, rec.current, rec.count] + ([rec.voltage] if rec.voltage is not None else [])
    if not np.isfinite(np.column_stack(cols)).all():
        raise UserError(f"{path}: NaN or infinite values; remove the damaged samples")
    if np.any(np.diff(rec.t) <= 0):
        raise UserError(f"{path}: time must increase from sample to sample (t in s)")
    if np.abs(rec.duty).max() > 1.0 + 1e-9:
        raise UserError(f"{path}: duty goes beyond ±1; give it as a fraction (-1..1), not percent")
    check_units(rec, path)
    # the shaft cannot change speed by more than its torque allows: a jump of many counts
    # between neighbours that come back is a glitch, a steady excess is the wrong --cpr
    dc = np.diff(rec.count)
    speed = np.abs(dc) / np.diff(rec.t) * 2 * math.pi / rec.cpr
    if speed.max() > 150.0:
        raise UserError(f"{path}: the encoder implies {speed.max():.0f} rad/s at the output shaft, "
                        f"beyond any 12 V gearmotor: counts jump (noise) or --cpr {rec.cpr} is wrong")
    dd = np.diff(dc)
    if np.abs(dd).max() * 2 * math.pi / rec.cpr / rec.dt ** 2 > 5000.0:
        raise UserError(f"{path}: the encoder count jumps (an acceleration beyond 5000 rad/s² "
                        "between samples): check the encoder wiring and noise")
    moving = np.abs(rec.duty) > 0.15
    if moving.sum() > 20:
        w = np.gradient(rec.angle, rec.t)[moving]
        along = float(np.mean(np.sign(rec.duty[moving]) * w))
        if along < -REST_RAD_S:
            raise UserError(f"{path}: counts fall while duty is positive: the encoder (or the motor) "
                            "is wired reversed; swap A/B or pass --reverse-encoder")
        corr = float(np.mean(np.sign(rec.duty[moving]) * rec.current[moving]))
        if corr < 0:
            raise UserError(f"{path}: the current runs against the duty (mean {corr:.3f} A); the "
                            "sensor is wired the other way round: negate the current column")


MAX_DT_S = 0.2  # a rig samples at 100 Hz or more: a median step this long is not seconds


def check_units(rec: Recording, path) -> None:
    """The columns' units, before any work: time in seconds, the encoder in whole counts,
    the voltage the motor's terminals see (duty × supply), not the supply itself."""
    dt = float(np.median(np.diff(rec.t)))
    if dt > MAX_DT_S:
        raise UserError(f"{path}: the samples are {dt:g} apart in t; the t column must be in seconds "
                        "(is it in milliseconds or microseconds?)")
    frac = np.abs(rec.count - np.round(rec.count))
    if frac.max() > 1e-6:
        raise UserError(f"{path}: the count column holds fractions ({rec.count[int(np.argmax(frac))]:.6g}); "
                        f"it must be whole encoder counts ({rec.cpr} per output revolution, --cpr), "
                        "not radians or revolutions")
    if rec.voltage is None:
        return
    on = np.abs(rec.duty) > 0.05
    off = np.abs(rec.duty) < 0.005
    if off.sum() > 10 and float(np.median(np.abs(rec.voltage[off]))) > 1.0:
        raise UserError(f"{path}: the voltage column reads {float(np.median(rec.voltage[off])):.3g} V while the "
                        "duty is 0: it holds the supply, not the motor's terminal voltage (duty × supply); "
                        "drop the column, or give duty × supply")
    if on.sum() > 10:
        ratio = rec.voltage[on] / rec.duty[on]
        q1, med, q3 = np.percentile(ratio, [25, 50, 75])
        if not med > 0 or (q3 - q1) > 0.2 * abs(med):
            raise UserError(f"{path}: the voltage column does not follow duty × supply (voltage/duty "
                            f"spreads {q1:.3g}…{q3:.3g} V): it must be the motor's terminal voltage in V; "
                            "drop the column to use the supply from the datasheet")


def check_current_scale(rec: Recording, stall_current_a: float, path) -> None:
    """A current far beyond the motor's stall current is in the wrong unit (mA)."""
    peak = float(np.abs(rec.current).max())
    if peak > 3 * stall_current_a:
        raise UserError(f"{path}: the current reaches {peak:.4g} A, {peak / stall_current_a:.0f} times "
                        f"the datasheet's stall current ({stall_current_a:g} A): is it in mA? the "
                        "current column must be in amperes")


def reverse_encoder(rec: Recording) -> Recording:
    """The same recording with the encoder counting the other way (A and B swapped)."""
    from dataclasses import replace

    return replace(rec, count=-rec.count)


def current_offset(rec: Recording) -> float:
    """Sensor offset [A]: the mean reading while the bridge is off and the shaft at rest."""
    w = np.gradient(rec.angle, rec.t)
    rest = (rec.duty == 0) & (np.abs(w) < REST_RAD_S)
    rest &= np.convolve(rest, np.ones(21) / 21, mode="same") > 0.999  # well inside rest periods
    return float(np.mean(rec.current[rest])) if rest.sum() >= 20 else 0.0


def runs(rec: Recording) -> list[Run]:
    edges = np.flatnonzero(np.diff(rec.duty) != 0) + 1
    bounds = np.concatenate([[0], edges, [len(rec.t)]])
    return [Run(int(a), int(b), float(rec.duty[a])) for a, b in zip(bounds[:-1], bounds[1:])]


def steady_segments(rec: Recording, dropped: dict | None = None) -> list[tuple[int, int, float]]:
    """(start, stop, duty) of the settled part of every nonzero-duty run.  ``dropped``
    counts the runs left out, by why: ``short`` (less than MIN_STEADY_S of settled time,
    or samples missing inside it), ``unsettled`` (still accelerating), ``not_turning``."""
    out = []
    dropped = {} if dropped is None else dropped
    for key in ("short", "unsettled", "not_turning"):
        dropped.setdefault(key, 0)
    for r in runs(rec):
        if r.duty == 0:
            continue
        a = int(np.searchsorted(rec.t, rec.t[r.start] + STEADY_SKIP_S - 1e-9))
        if a >= r.stop - 1:
            dropped["short"] += 1
            continue
        span = rec.t[r.stop - 1] - rec.t[a]
        # in time, not samples: a run whose frames were lost on the wire is as short as it is
        if span < MIN_STEADY_S or (r.stop - a - 1) < 0.9 * span / rec.dt:
            dropped["short"] += 1
            continue
        th = rec.angle
        mid = (a + r.stop) // 2
        w1 = (th[mid] - th[a]) / (rec.t[mid] - rec.t[a])
        w2 = (th[r.stop - 1] - th[mid]) / (rec.t[r.stop - 1] - rec.t[mid])
        quant = 2 * math.pi / rec.cpr / ((r.stop - a) * rec.dt / 2)
        if abs(w2) < 4 * quant:
            dropped["not_turning"] += 1  # below breakaway
            continue
        if abs(w1 - w2) > max(0.02 * abs(w2), 4 * quant):
            dropped["unsettled"] += 1  # still accelerating
            continue
        out.append((a, r.stop, r.duty))
    return out


def acceleration_stages(rec: Recording) -> list[int]:
    """Sample index of every step from duty 0 (shaft at rest) to a nonzero duty."""
    rs = runs(rec)
    out = []
    for prev, r in zip(rs, rs[1:]):
        at_rest = r.start >= 6 and rec.count[r.start - 1] == rec.count[r.start - 6]
        if prev.duty == 0 and r.duty != 0 and (r.stop - r.start) * rec.dt >= ACCEL_WINDOW_S and at_rest:
            out.append(r.start)
    return out


def coasts(rec: Recording) -> list[int]:
    """Sample index of every step from a nonzero duty down to 0 with the shaft turning."""
    rs = runs(rec)
    w = np.gradient(rec.angle, rec.t)
    out = []
    for prev, r in zip(rs, rs[1:]):
        if prev.duty != 0 and r.duty == 0 and (r.stop - r.start) * rec.dt >= COAST_WINDOW_S \
                and abs(w[r.start - 2]) > 3.0:
            out.append(r.start)
    return out
