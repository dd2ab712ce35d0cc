"""``twr recover``: every readable record of a damaged or cut MCAP log, written into a
finished file.

A log is read record by record at its top level.  A record that does not parse (a chunk
whose compressed bytes or CRC are damaged, a length that runs past the end) is skipped
and the reader resynchronises on the next whole chunk, found by scanning forward for a
chunk header whose data decompresses to its stated CRC: mcap's own ``StreamReader`` stops
at the first damage and loses every later chunk.  Schemas and channels are gathered from
every readable place first (chunks and the summary section), so messages after a damaged
chunk that held their channel record are kept.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from twr.common.files import MCAP_MAGIC as MAGIC

from .mcaplog import check_mcap, toolkit_version

OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_METADATA = 0x02, 0x03, 0x04, 0x05, 0x06, 0x0C
KNOWN_OPCODES = frozenset(range(0x01, 0x10))
# a chunk header's compression string: what the MCAP spec names (the writer uses zstd)
COMPRESSIONS = (b"", b"zstd", b"lz4")


@dataclass
class Skip:
    """A damaged stretch of the file: ``offset`` and ``length`` in bytes, and the log times
    of the last message read before it and the first after it (ns; None at an end)."""
    offset: int
    length: int
    before_ns: int | None = None
    after_ns: int | None = None


@dataclass
class Scan:
    records: list = field(default_factory=list)  # Schema | Channel | Message | Metadata, in file order
    skips: list[Skip] = field(default_factory=list)


def _parse(data: bytes, pos: int) -> tuple[list, int] | None:
    """The records of the top-level record at ``pos`` and the position after it, or None
    when it does not parse (damage)."""
    if pos + 9 > len(data) or data[pos] not in KNOWN_OPCODES:
        return None
    op = data[pos]
    (length,) = struct.unpack_from("<Q", data, pos + 1)
    end = pos + 9 + length
    if end > len(data):
        return None
    stream = ReadDataStream(BytesIO(data[pos + 9:end]))
    try:
        if op == OP_CHUNK:
            return breakup_chunk(Chunk.read(stream), validate_crc=True), end
        if op == OP_SCHEMA:
            return [Schema.read(stream)], end
        if op == OP_CHANNEL:
            return [Channel.read(stream)], end
        if op == OP_MESSAGE:
            return [Message.read(stream, length)], end
        if op == OP_METADATA:
            return [Metadata.read(stream)], end
    except Exception:  # noqa: BLE001 — any parser error on untrusted bytes is damage
        return None
    return [], end  # an index, statistics, attachment, the header or the footer: nothing to keep


def _is_chunk_start(data: bytes, pos: int) -> bool:
    """A cheap look at a candidate chunk header before the full (CRC-checked) parse."""
    if data[pos] != OP_CHUNK or pos + 9 + 40 > len(data):
        return False
    (length,) = struct.unpack_from("<Q", data, pos + 1)
    if pos + 9 + length > len(data):
        return False
    (clen,) = struct.unpack_from("<I", data, pos + 9 + 28)
    return clen <= 4 and data[pos + 9 + 32:pos + 9 + 32 + clen] in COMPRESSIONS


def _end_if_framed(data: bytes, pos: int) -> tuple[int, tuple[list, int] | None] | None:
    """Where the record at ``pos`` ends, when its header is plausible and another record
    (or the closing magic) follows it, and that record's :func:`_parse` (None at the magic)."""
    if pos + 9 > len(data) or data[pos] not in KNOWN_OPCODES:
        return None
    end = pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    if end > len(data):
        return None
    if data[end:] == MAGIC:
        return end, None
    following = _parse(data, end)
    return (end, following) if following is not None else None


def _resync(data: bytes, pos: int) -> tuple[int, tuple[list, int]] | None:
    """Where the first whole chunk after ``pos`` starts (one that parses with a valid CRC)
    and what :func:`_parse` makes of it; None when none follows."""
    q = pos + 1
    while True:
        q = data.find(bytes([OP_CHUNK]), q)
        if q < 0:
            return None
        if _is_chunk_start(data, q):
            got = _parse(data, q)
            if got is not None and got[0]:
                return q, got
        q += 1


def scan(data: bytes) -> Scan:
    """Every readable record of an MCAP file's bytes, and the damaged stretches skipped
    with the log times of the messages around each."""
    out = Scan()
    before: list[int] = []  # records read before each skip
    pos, n = len(MAGIC), len(data)
    parsed = None  # the record at pos, when the damage check already parsed it
    while pos < n:
        if n - pos == len(MAGIC) and data[pos:] == MAGIC:
            break  # the closing magic of a finished file
        got, parsed = parsed or _parse(data, pos), None
        if got is None:
            before.append(len(out.records))
            framed = _end_if_framed(data, pos)
            if framed is not None:  # the record's frame is whole, its content damaged: skip just it
                end, parsed = framed
                out.skips.append(Skip(pos, end - pos))
                pos = end
                continue
            found = _resync(data, pos)
            if found is None:
                out.skips.append(Skip(pos, n - pos))
                break
            q, got = found
            out.skips.append(Skip(pos, q - pos))
            pos = q
        recs, end = got
        out.records.extend(recs)
        if data[pos] == OP_FOOTER:
            break
        pos = end
    times = [(i, r.log_time) for i, r in enumerate(out.records) if isinstance(r, Message)]
    for skip, k in zip(out.skips, before):
        earlier = [t for i, t in times if i < k]
        skip.before_ns = max(earlier) if earlier else None
        skip.after_ns = next((t for i, t in times if i >= k), None)
    return out


def recover(src: Path, dst: Path) -> dict:
    """Rewrite every readable record of ``src`` into a finished MCAP at ``dst`` (atomic).

    Returns ``messages`` (count per topic), ``last_log_time_ns``, ``first_log_time_ns``,
    ``skipped`` (the damaged stretches: offset, bytes, the log times around them) and
    ``orphans`` (messages whose channel record was nowhere readable)."""
    check_mcap(src)
    data = Path(src).read_bytes()
    sc = scan(data)
    schemas = {r.id: r for r in sc.records if isinstance(r, Schema)}
    channels = {r.id: r for r in sc.records if isinstance(r, Channel)}
    tmp = dst.with_name(f".{dst.name}.partial")
    counts: dict[str, int] = {}
    first_ns = last_ns = None
    orphans = 0
    try:
        with open(tmp, "wb") as f:
            w = Writer(f, compression=CompressionType.ZSTD)
            w.start(profile="", library=f"twr-toolkit {toolkit_version()} (recovered)")
            sids: dict[int, int] = {}
            cids: dict[int, int] = {}
            for rec in sc.records:
                if isinstance(rec, Metadata):
                    w.add_metadata(rec.name, rec.metadata)
                    continue
                if not isinstance(rec, Message):
                    continue
                ch = channels.get(rec.channel_id)
                if ch is None:
                    orphans += 1
                    continue
                if ch.id not in cids:
                    sid = 0
                    schema = schemas.get(ch.schema_id)
                    if schema is not None:
                        if schema.id not in sids:
                            sids[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                        sid = sids[schema.id]
                    cids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, sid, ch.metadata)
                w.add_message(cids[ch.id], log_time=rec.log_time, data=rec.data,
                              publish_time=rec.publish_time, sequence=rec.sequence)
                counts[ch.topic] = counts.get(ch.topic, 0) + 1
                first_ns = rec.log_time if first_ns is None else min(first_ns, rec.log_time)
                last_ns = rec.log_time if last_ns is None else max(last_ns, rec.log_time)
            w.finish()
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, dst)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return {"messages": counts, "first_log_time_ns": first_ns, "last_log_time_ns": last_ns,
            "skipped": sc.skips, "orphans": orphans}
