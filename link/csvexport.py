"""MCAP log to CSV: one file per channel, host, device and publish time in seconds."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from twr.common.errors import UserError
from twr.common.files import atomic_write

from .catalog import CATALOG
from .mcaplog import RAW_ENCODING, read_records

TIME_COLUMNS = ("host_time_s", "device_time_s", "publish_time_s", "seq")


@dataclass(frozen=True)
class ExportResult:
    files: tuple  # Path of every CSV written
    rows: int


def export_csv(log: Path, folder: Path, topics: Iterable[str] | None = None) -> ExportResult:
    """Write ``folder/<topic>.csv`` for every channel of ``log`` (or only ``topics``: full
    topics like ``/twip/imu_raw`` or message names).  Columns: host_time_s, device_time_s,
    publish_time_s, seq, then the fields in SI units.  Raises UserError naming the channels
    the log has when a topic is not among them."""
    log, folder = Path(log), Path(folder)
    wanted = set(topics or ())
    seen: set[str] = set()
    rows: dict[str, list] = {}
    headers: dict[str, list[str]] = {}
    for item in read_records(log):
        if not isinstance(item, tuple):
            continue
        _, ch, msg = item
        name = ch.topic.rsplit("/", 1)[-1]
        seen.add(ch.topic)
        if wanted and ch.topic not in wanted and name not in wanted:
            continue
        if ch.message_encoding == RAW_ENCODING:
            continue  # raw bytes: `twr decode` reads them, a CSV cannot
        doc = json.loads(msg.data)
        if ch.topic not in headers:
            fields = list(CATALOG[name].field_names) if name in CATALOG else \
                [k for k, v in doc.items() if not isinstance(v, (dict, list)) and k not in ("seq", "t_us")]
            headers[ch.topic] = fields
            rows[ch.topic] = []
        dev = doc.get("t_us")
        rows[ch.topic].append([f"{msg.log_time / 1e9:.9f}",
                               "" if dev is None else f"{dev / 1e6:.6f}",
                               f"{msg.publish_time / 1e9:.9f}", doc.get("seq", msg.sequence),
                               *(doc.get(f) for f in headers[ch.topic])])
    unknown = sorted(w for w in wanted if not any(t == w or t.rsplit("/", 1)[-1] == w for t in seen))
    if unknown:
        raise UserError(f"{log}: no channel {', '.join(unknown)}; the log has "
                        f"{', '.join(sorted(seen)) or 'no channel'}")
    if not rows:
        raise UserError(f"{log}: no message on {'those topics' if wanted else 'any channel'}"
                        f"{' (' + ', '.join(sorted(wanted)) + ')' if wanted else ''}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"cannot create {folder}: {e.strerror}; choose a writable --csv DIR") from None
    written = []
    for topic, body in rows.items():
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([*TIME_COLUMNS, *headers[topic]])
        w.writerows(body)
        path = folder / f"{topic.strip('/').replace('/', '_')}.csv"
        atomic_write(path, buf.getvalue().encode())
        written.append(path)
    return ExportResult(tuple(written), sum(len(b) for b in rows.values()))


__all__ = ["ExportResult", "export_csv"]


def write_csvs(directory: Path, rows: dict[str, list]) -> None:
    """``DIR/<message>.csv`` per message of ``rows`` (name -> decoded messages): seq, t_us,
    then the catalog's fields."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create {directory}: {exc.strerror}; choose a writable --csv DIR")
    for name, msgs in rows.items():
        fields = CATALOG[name].field_names
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(("seq", "t_us", *fields))
        for m in msgs:
            w.writerow((m.seq, m.t_us, *(m.fields[f] for f in fields)))
        atomic_write(directory / f"{name}.csv", buf.getvalue().encode())


def read_columns(path: Path, header: list[str], reader, columns: tuple[str, ...]):
    """The named ``columns`` of a CSV this module wrote, as an (N, len(columns)) float array:
    ``reader`` is a csv.reader past the ``header`` row.  One line naming the file and the
    line where a number is missing."""
    import numpy as np

    col = [header.index(c) for c in columns]
    rows = []
    for line, row in enumerate(reader, start=2):
        if not row:
            continue
        try:
            rows.append([float(row[i]) for i in col])
        except (ValueError, IndexError):
            raise UserError(f"{path}: line {line} lacks a number in one of the columns "
                            f"{','.join(columns)}; the file is truncated or damaged there") from None
    return np.array(rows, float).reshape(-1, len(columns))
