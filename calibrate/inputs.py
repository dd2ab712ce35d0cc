"""IMU recordings in: MCAP logs (``imu_raw``), CSV files, BROAD trials.  Raw counts and
non-SI units are converted here, once, with the full-scale range named.

CSV: a header ``t,ax,ay,az,gx,gy,gz`` (t in seconds), then one row per sample.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.common.errors import UserError
from twr.models.imu import G, accel_si_per_count, gyro_si_per_count

CSV_COLUMNS = ("t", "ax", "ay", "az", "gx", "gy", "gz")
MAX_DT_S = 0.5          # an IMU log sampled slower than 2 Hz has its time in ms (or µs)
MAX_RATE_RAD_S = 35.0   # ±2000 °/s, the MPU9250's widest range: beyond it, not rad/s
MAX_REST_RATE_RAD_S = 0.3  # 17 °/s at rest: far beyond a MEMS gyro's bias (MPU9250 ±5 °/s)
REST_WINDOW_S = 1.0
STEADY_FACTOR = 4.0     # a window this much noisier than the stillest one is not at rest
ACCEL_UNITS = ("m/s2", "g", "counts")
GYRO_UNITS = ("rad/s", "deg/s", "counts")


@dataclass
class ImuRecording:
    """``t`` (N,) s from the first sample; ``acc`` (N, 3) m/s², ``gyr`` (N, 3) rad/s in
    nominal units (counts times the datasheet sensitivity), sensor frame."""

    t: np.ndarray
    acc: np.ndarray
    gyr: np.ndarray
    source: dict = field(default_factory=dict)

    @property
    def sample_rate(self) -> float:
        return (len(self.t) - 1) / (self.t[-1] - self.t[0]) if len(self.t) > 1 else float("nan")


Recording = ImuRecording  # the name earlier versions used



@dataclass(frozen=True)
class CsvUnits:
    """The units of a CSV's columns: ``accel_unit`` m/s2, g or counts, ``gyro_unit`` rad/s,
    deg/s or counts; counts need the full-scale range (``accel_fs_g``, ``gyro_fs_dps``)."""

    accel_unit: str = "m/s2"
    gyro_unit: str = "rad/s"
    accel_fs_g: int | None = None
    gyro_fs_dps: int | None = None


def read(path: Path, units: CsvUnits = CsvUnits()) -> Recording:
    """An MCAP log or a CSV (in ``units``)."""
    from twr.common.files import is_mcap

    path = Path(path)
    rec = read_mcap(path) if is_mcap(path) else read_csv(path, units)
    _check(rec, path)
    return rec


def read_mcap(path: Path) -> Recording:
    from twr.link.mcaplog import read_message

    docs, meta = read_message(path, "imu_raw", "log a device that streams imu_raw "
                                               "(`twr log PORT --out FILE.mcap`)")
    device = device_identity(meta)
    rows = []
    for d in docs:
        try:  # each sample in its own full-scale range: a firmware may change it mid-log
            ka, kg = accel_si_per_count(d["accel_fs_g"]), gyro_si_per_count(d["gyro_fs_dps"])
        except (KeyError, TypeError):
            raise UserError(f"{path}: an imu_raw message has a full-scale range the MPU9250 has not "
                            f"(±{d['accel_fs_g']} g, ±{d['gyro_fs_dps']} °/s)") from None
        rows.append((d["t_us"], d["ax"] * ka, d["ay"] * ka, d["az"] * ka,
                     d["gx"] * kg, d["gy"] * kg, d["gz"] * kg, d["accel_fs_g"], d["gyro_fs_dps"]))
    a = np.array(rows, float)
    src = {"file": str(path), "format": "mcap", "accel_fs_g": int(a[-1, 7]), "gyro_fs_dps": int(a[-1, 8])}
    if device:
        src["device"] = device
    return Recording((a[:, 0] - a[0, 0]) / 1e6, a[:, 1:4], a[:, 4:7], src)


IDENTITY_KEYS = ("robot", "board", "serial")


def device_identity(hello: dict) -> dict:
    """Which device a recording or a calibration came from: the ``hello`` fields robot,
    board and serial (as strings; those it has)."""
    return {k: str(hello[k]) for k in IDENTITY_KEYS if hello.get(k) not in (None, "")}


def identity_mismatch(calibrated_on: dict | None, recorded_on: dict | None) -> str | None:
    """A line saying how the device a calibration was fitted on differs from the one a
    recording came from, or None when they agree (or either is unknown)."""
    if not calibrated_on or not recorded_on:
        return None
    diff = [k for k in IDENTITY_KEYS if k in calibrated_on and k in recorded_on
            and calibrated_on[k] != recorded_on[k]]
    if not diff:
        return None

    def name(d: dict) -> str:
        return " ".join(f"{k} {d[k]}" for k in IDENTITY_KEYS if k in d)
    return (f"the calibration was fitted on {name(calibrated_on)}, the recording comes from "
            f"{name(recorded_on)}: another IMU's errors (calibrate this device)")


def read_csv(path: Path, units: CsvUnits = CsvUnits()) -> Recording:
    try:
        return _parse_csv(path, units)
    except UnicodeDecodeError:
        raise UserError(f"{path} is neither an MCAP log nor a text CSV (bytes that are not "
                        "UTF-8 text)") from None


def _parse_csv(path: Path, units: CsvUnits) -> Recording:
    accel_unit, gyro_unit = units.accel_unit, units.gyro_unit
    accel_fs, gyro_fs = units.accel_fs_g, units.gyro_fs_dps
    if accel_unit == "counts" and accel_fs is None:
        raise UserError("--accel-unit counts needs the full-scale range: add --accel-fs 2|4|8|16")
    if gyro_unit == "counts" and gyro_fs is None:
        raise UserError("--gyro-unit counts needs the full-scale range: add --gyro-fs 250|500|1000|2000")
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise UserError(f"{path} is empty") from None
        except UnicodeDecodeError:
            raise UserError(f"{path} is neither an MCAP log nor a text CSV") from None
        if set(EXPORT_IMU_COLUMNS) <= set(header):  # `twr export`'s imu_raw.csv
            return _parse_export(path, header, reader)
        if header[:7] != list(CSV_COLUMNS):
            raise UserError(f"{path}: the header is {','.join(header) or 'empty'}; a CSV needs the "
                            f"columns {','.join(CSV_COLUMNS)} (t in s), or the imu_raw.csv of "
                            "`twr export`")
        rows = []
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) < 7:
                raise UserError(f"{path}: line {line} has {len(row)} of the 7 columns; the file is "
                                "truncated or damaged there")
            try:
                rows.append([float(x) for x in row[:7]])
            except ValueError:
                raise UserError(f"{path}: line {line} is not numeric ({','.join(row[:7])[:60]})") from None
    if not rows:
        raise UserError(f"{path}: a header but no samples")
    a = np.array(rows)
    ka = {"m/s2": 1.0, "g": G}.get(accel_unit) or accel_si_per_count(accel_fs)
    kg = {"rad/s": 1.0, "deg/s": math.radians(1.0)}.get(gyro_unit) or gyro_si_per_count(gyro_fs)
    src = {"file": str(path), "format": "csv", "accel_unit": accel_unit, "gyro_unit": gyro_unit}
    if accel_fs:
        src["accel_fs_g"] = accel_fs
    if gyro_fs:
        src["gyro_fs_dps"] = gyro_fs
    return Recording(a[:, 0] - a[0, 0], a[:, 1:4] * ka, a[:, 4:7] * kg, src)


# the imu_raw CSV `twr export` writes: device time, counts, each row's full-scale ranges
EXPORT_IMU_COLUMNS = ("device_time_s", "ax", "ay", "az", "gx", "gy", "gz", "accel_fs_g", "gyro_fs_dps")


def _parse_export(path: Path, header: list[str], reader) -> Recording:
    """An imu_raw CSV of `twr export`: t from device_time_s, counts in each row's ranges."""
    from twr.link.csvexport import read_columns

    a = read_columns(path, header, reader, EXPORT_IMU_COLUMNS)
    if not len(a):
        raise UserError(f"{path}: a header but no samples")
    try:
        ka = np.array([accel_si_per_count(int(v)) for v in a[:, 7]])[:, None]
        kg = np.array([gyro_si_per_count(int(v)) for v in a[:, 8]])[:, None]
    except (KeyError, TypeError):
        raise UserError(f"{path}: a row has a full-scale range the MPU9250 has not (accel_fs_g "
                        "2|4|8|16, gyro_fs_dps 250|500|1000|2000)") from None
    src = {"file": str(path), "format": "twr export csv", "accel_fs_g": int(a[-1, 7]),
           "gyro_fs_dps": int(a[-1, 8])}
    return Recording(a[:, 0] - a[0, 0], a[:, 1:4] * ka, a[:, 4:7] * kg, src)


def _check(rec: Recording, path: Path) -> None:
    bad = ~np.isfinite(np.column_stack([rec.t, rec.acc, rec.gyr])).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise UserError(f"{path}: {int(bad.sum())} samples hold NaN or infinite values (the first at "
                        f"t = {rec.t[first] if np.isfinite(rec.t[first]) else first}); remove them")
    if len(rec.t) > 1 and np.any(np.diff(rec.t) <= 0):
        raise UserError(f"{path}: time must increase from sample to sample; check the t column (s)")
    if len(rec.t) < 2:
        raise UserError(f"{path}: {len(rec.t)} sample; a recording needs many")
    dt = float(np.median(np.diff(rec.t)))
    if dt > MAX_DT_S:
        raise UserError(f"{path}: the samples are {dt:g} s apart; the t column must be in seconds "
                        "(is it in milliseconds or microseconds?)")
    if rec.source.get("format") == "mcap":
        return  # raw counts and their full-scale range come from the catalog: no unit to guess
    unit = rec.source.get("gyro_unit", "rad/s")
    peak = float(np.abs(rec.gyr).max())
    if peak > MAX_RATE_RAD_S:
        raise UserError(f"{path}: the gyroscope reads up to {peak:.4g} rad/s (as {unit}), beyond the "
                        f"MPU9250's ±2000 °/s: is it in deg/s or counts? pass --gyro-unit")
    rest = rest_rate(rec)
    if rest is not None and np.linalg.norm(rest) > MAX_REST_RATE_RAD_S:
        raise UserError(f"{path}: where the sensor is stillest the gyroscope reads "
                        f"{np.linalg.norm(rest):.3g} rad/s (as {unit}), beyond any MEMS gyro's bias: is "
                        "it in deg/s or counts? pass --gyro-unit (if the sensor never rested, the "
                        "recording turns steadily throughout: record a second at rest first)")


def rest_rate(rec: Recording) -> np.ndarray | None:
    """Mean gyro rate [rad/s] where the sensor rests: of the one-second windows whose
    accelerometer *and* gyroscope are as steady as the stillest ones, the one turning
    least (a steady turn is as steady as rest, so steadiness alone cannot tell them
    apart); None when the recording is shorter than a window."""
    dt = float(np.median(np.diff(rec.t)))
    n = int(round(REST_WINDOW_S / dt))
    if n < 5 or len(rec.t) < n:
        return None

    def windows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = np.cumsum(np.vstack([np.zeros((1, 3)), x]), axis=0)
        c2 = np.cumsum(np.vstack([np.zeros((1, 3)), x ** 2]), axis=0)
        mean = (c[n:] - c[:-n]) / n
        return mean, np.maximum((c2[n:] - c2[:-n]) / n - mean ** 2, 0.0).sum(axis=1)

    _, acc_var = windows(rec.acc)
    gyr_mean, gyr_var = windows(rec.gyr)
    steady = (acc_var <= STEADY_FACTOR * max(acc_var.min(), 1e-8)) & \
        (gyr_var <= STEADY_FACTOR * max(gyr_var.min(), 1e-10))
    if not steady.any():
        steady = acc_var <= acc_var.min()
    rate = np.linalg.norm(gyr_mean, axis=1)
    k = int(np.flatnonzero(steady)[np.argmin(rate[steady])])
    return gyr_mean[k]


def write_csv(path: Path, header: tuple, columns: np.ndarray) -> None:
    """Atomic CSV of (N, len(header)) values."""
    import io

    from twr.common.files import atomic_write

    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, columns, delimiter=",", fmt="%.9g")
    atomic_write(Path(path), buf.getvalue().encode())
