"""Vectorised decoding of a whole binary capture into numpy columns.

Where :class:`link.Decoder` handles a live stream frame by frame, this decodes
a complete buffer at once: delimiters, the COBS code chain, the CRC and the
field unpacking all run as numpy operations over every frame in parallel.
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass

import numpy as np
from numpy.lib import recfunctions as rfn

from .catalog import BY_ID, CATALOG, HEADER, PROTOCOL_VERSION, MessageDef
from .decoder import SeqGaps
from .frame import MAX_STUFFED, STUFFED_SIZES

# Every catalog frame is shorter than one COBS block (254 bytes, asserted in
# link.frame), so a valid frame never holds a 0xFF code and unstuffing is "drop
# the first code byte, zero the others": this is what makes the vectorised path exact.

_NP = {"B": "u1", "b": "i1", "H": "u2", "h": "i2", "I": "u4", "i": "i4", "Q": "u8",
       "f": "f4", "d": "f8"}


def _table8() -> np.ndarray:
    return np.array([binascii.crc_hqx(bytes([i]), 0) for i in range(256)], dtype=np.uint16)


def _table16() -> np.ndarray:
    # crc(register r, bytes b0 b1) == T16[r ^ (b0 << 8 | b1)] for a 16-bit unreflected CRC
    t8 = _table8().astype(np.uint32)
    x = np.arange(65536, dtype=np.uint32)
    r = ((x & 0xFF) << 8) ^ t8[x >> 8]
    r = ((r << 8) & 0xFFFF) ^ t8[r >> 8]
    return r.astype(np.uint16)


_T8 = _table8()
_T16 = _table16()


def _dtype(m: MessageDef) -> np.dtype:
    names = ["_version", "_msg_id", "seq", "t_us"]
    formats = ["u1", "u1", "<u2", "<u4"]
    for f in m.fields:
        code = f.struct_code
        names.append(f.name)
        formats.append("S" + code[:-1] if code.endswith("s") else "<" + _NP[code])
    names.append("_crc")
    formats.append("<u2")
    return np.dtype({"names": names, "formats": formats})  # packed, like the wire


_DTYPES = {m.name: _dtype(m) for m in CATALOG.values()}


@dataclass(frozen=True)
class BatchResult:
    """Decoded columns per message (numpy structured arrays) and the counters."""

    columns: dict
    stats: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def crc16_rows(rows: np.ndarray, extra: int) -> np.ndarray:
    """CRC-16/CCITT-FALSE of every row of a (n, k) uint8 array followed by byte ``extra``."""
    n, k = rows.shape
    crc = np.full(n, 0xFFFF, dtype=np.uint16)
    even = k - (k & 1)
    if even:
        words = rows[:, :even].view(">u2")
        for j in range(words.shape[1]):
            crc = _T16[crc ^ words[:, j]]
    tail = [rows[:, even]] if k & 1 else []
    for col in tail + [np.full(n, extra, dtype=np.uint8)]:
        crc = (crc << np.uint16(8)) ^ _T8[(crc >> np.uint16(8)) ^ col]
    return crc


def _walk_cobs(a: np.ndarray, work: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Follow the COBS code chain of every span at once, zeroing its code bytes in ``work``.

    Returns the mask of spans whose chain is broken (or holds a 0xFF code).
    """
    bad = np.zeros(len(starts), dtype=bool)
    act = np.arange(len(starts))
    pos = starts.copy()
    first = True
    while act.size:
        p = pos[act]
        code = a[p]
        if not first:
            work[p] = 0
        bad[act[code == 0xFF]] = True
        nxt = p + code
        e = ends[act]
        bad[act[nxt > e]] = True
        pos[act] = nxt
        act = act[nxt < e]
        first = False
    return bad


def _decode_spans(a: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Decode the stuffed frames a[starts[k]:ends[k]].

    Returns (status per span: 0 ok, 1 crc, 2 framing, 3 unknown id; {name: (span index, records)}).
    """
    work = a.copy()
    bad = _walk_cobs(a, work, starts, ends)
    length = ends - starts - 1  # unstuffed length
    last = len(work) - 1
    version = work[np.minimum(starts + 1, last)]
    msg_id = work[np.minimum(starts + 2, last)]
    good = ~bad & (length >= HEADER.size + 2) & (version == PROTOCOL_VERSION)
    status = np.where(good, 3, 2).astype(np.int8)
    found = {}
    for mid, m in BY_ID.items():
        sel = good & (msg_id == mid)
        status[sel] = 2
        right = np.flatnonzero(sel & (length == m.frame_size))
        if not right.size:
            continue
        rows = work[starts[right, None] + 1 + np.arange(m.frame_size)]
        crc = crc16_rows(rows[:, :-2], m.schema_byte)
        ok = crc == (rows[:, -2].astype(np.uint16) | (rows[:, -1].astype(np.uint16) << 8))
        status[right] = np.where(ok, 0, 1)
        if ok.any():
            found[m.name] = (right[ok], np.ascontiguousarray(rows[ok]).view(_DTYPES[m.name]).ravel())
    return status, found


def decode_batch(buffer: bytes) -> BatchResult:
    """Decode every complete binary frame of ``buffer``.

    Returns a :class:`BatchResult`; ``result["imu_raw"]["gx"]`` is a column.
    Enum fields hold their label index, string fields bytes.  Bytes after the
    last delimiter are an incomplete frame and are ignored.  Like
    :class:`link.Decoder`, a rejected span is searched for a whole frame at its
    end (line noise glued to the front of a frame).
    """
    a = np.frombuffer(buffer, dtype=np.uint8)
    ends = np.flatnonzero(a == 0)
    starts = np.empty_like(ends)
    starts[:1] = 0
    starts[1:] = ends[:-1] + 1
    lengths = ends - starts
    oversize = lengths > MAX_STUFFED
    keep = (lengths > 0) & ~oversize
    over_starts, over_ends = starts[oversize], ends[oversize]
    starts, ends = starts[keep], ends[keep]
    status, found = _decode_spans(a, starts, ends)
    # frames are ordered by the offset of their delimiter
    found = {name: (ends[idx], rec) for name, (idx, rec) in found.items()}

    # second pass: a whole frame at the end of each rejected or oversize span
    failed = np.flatnonzero(status != 0)
    f_starts = np.concatenate([starts[failed], over_starts])
    f_ends = np.concatenate([ends[failed], over_ends])
    rescued = np.zeros(len(f_ends), dtype=bool)
    for size in STUFFED_SIZES:
        cand = np.flatnonzero(~rescued & (f_ends - f_starts > size))
        if not cand.size:
            continue
        st2, found2 = _decode_spans(a, f_ends[cand] - size, f_ends[cand])
        rescued[cand[st2 == 0]] = True
        for name, (idx, rec) in found2.items():
            pos0, rec0 = found.get(name, (idx[:0], rec[:0]))
            found[name] = (np.concatenate([pos0, f_ends[cand[idx]]]), np.concatenate([rec0, rec]))

    stats = {"frames": 0, "by_message": {}, "crc_errors": int(np.count_nonzero(status == 1)),
             "framing_errors": int(np.count_nonzero(status == 2)),
             "oversize": int(np.count_nonzero(oversize)),
             "unknown_ids": int(np.count_nonzero(status == 3))}
    columns = {}
    gaps = SeqGaps()
    # where the device rebooted (a hello with seq 0): every message's count restarts there
    reboots = np.zeros(0, np.int64)
    if "hello" in found:
        h_pos, h_rec = found["hello"]
        reboots = np.sort(h_pos[h_rec["seq"] == 0])
    for name in CATALOG:
        if name not in found:
            continue
        idx, rec = found[name]
        rec = rec[np.argsort(idx, kind="stable")]
        cols = rfn.repack_fields(rec[["seq", "t_us", *CATALOG[name].field_names]])
        columns[name] = cols
        stats["frames"] += len(cols)
        stats["by_message"][name] = len(cols)
        pos = np.sort(idx)
        for part in np.split(cols["seq"], np.searchsorted(pos, reboots, side="left")):
            gaps.reboot()
            gaps.run(name, part)
    stats.update(gaps.stats())
    return BatchResult(columns, stats)
