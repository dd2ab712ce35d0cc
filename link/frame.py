"""Framing for both dialects: CRC-16/CCITT-FALSE, COBS, the text line format.

Binary frame before stuffing (little-endian)::

    version u8 | msg_id u8 | seq u16 | t_us u32 | payload | crc u16

``crc`` covers every byte before it followed by the message's schema byte,
which is not transmitted.  The frame is COBS-stuffed and ends with 0x00.

Text line::

    $<name>,<seq>,<t_us>,<field>,...*HH\\r\\n

with ``HH`` the XOR of every byte between ``$`` and ``*``.
"""

from __future__ import annotations

import binascii
import struct
from typing import Any, Mapping, NamedTuple

from .catalog import BY_ID, CATALOG, HEADER, MAX_FRAME, PROTOCOL_VERSION, MessageDef

MAX_STUFFED = MAX_FRAME + MAX_FRAME // 254 + 1  # COBS overhead, delimiter excluded
MAX_LINE = 1024
#: stuffed lengths (delimiter excluded) of every catalog frame, ascending: each is
#: frame_size + 1 because no catalog frame is long enough to need a 0xFF COBS code
STUFFED_SIZES = tuple(sorted({m.frame_size + 1 for m in CATALOG.values()}))
assert all(m.frame_size < 254 for m in CATALOG.values())
_F32 = struct.Struct("<f")
_HEX = b"0123456789ABCDEF"


class Message(NamedTuple):
    """One decoded message. ``fields`` maps catalog field names to values in SI units."""

    name: str
    seq: int
    t_us: int
    fields: dict


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR)."""
    return binascii.crc_hqx(data, crc)


def cobs_encode(data: bytes) -> bytes:
    """COBS-stuff ``data`` (no delimiter appended)."""
    out = bytearray()
    for block in data.split(b"\x00"):
        while len(block) >= 254:
            out.append(0xFF)
            out += block[:254]
            block = block[254:]
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def cobs_decode(enc: bytes) -> bytes | None:
    """Undo COBS stuffing; ``None`` when ``enc`` is not a valid COBS block."""
    n = len(enc)
    out = bytearray()
    i = 0
    while i < n:
        code = enc[i]
        j = i + code
        if code == 0 or j > n:
            return None
        out += enc[i + 1:j]
        if code != 0xFF and j < n:
            out.append(0)
        i = j
    return bytes(out)


# ---------------------------------------------------------------- values

def _wire_values(m: MessageDef, fields: Mapping[str, Any]) -> list:
    missing = [n for n in m.field_names if n not in fields]
    if missing:
        raise ValueError(f"{m.name}: missing field(s) {', '.join(missing)}")
    extra = sorted(set(fields) - set(m.field_names))
    if extra:
        raise ValueError(f"{m.name}: unknown field(s) {', '.join(extra)}")
    vals = []
    for f in m.fields:
        v = fields[f.name]
        if f.wire == "enum":
            if isinstance(v, str):
                if v not in f.labels:
                    raise ValueError(f"{m.name}.{f.name}: {v!r} is not one of {', '.join(f.labels)}")
                v = f.labels.index(v)
        elif f.wire.startswith("str"):
            v = v.encode("ascii") if isinstance(v, str) else bytes(v)
            if len(v) > f.str_len or any(c in v for c in b",*$\r\n\x00"):
                raise ValueError(f"{m.name}.{f.name}: at most {f.str_len} ASCII characters, no ',', '*', '$' or control characters")
        elif not f.is_float:
            v = int(v)
        else:
            v = float(v)
        vals.append(v)
    return vals


def _python_values(m: MessageDef, raw: tuple) -> dict:
    out = {}
    for f, v in zip(m.fields, raw):
        if f.wire == "enum":
            v = f.labels[v] if v < len(f.labels) else v
        elif f.wire.startswith("str"):
            v = v.rstrip(b"\x00").decode("ascii", "replace")
        out[f.name] = v
    return out


# ---------------------------------------------------------------- encode

def encode(name: str, fields: Mapping[str, Any], seq: int = 0, t_us: int = 0,
           dialect: str = "binary") -> bytes:
    """Encode one message as a complete binary frame (with 0x00) or text line (with CRLF)."""
    try:
        m = CATALOG[name]
    except KeyError:
        raise ValueError(f"unknown message {name!r}; known: {', '.join(CATALOG)}") from None
    vals = _wire_values(m, fields)
    seq &= 0xFFFF
    t_us &= 0xFFFFFFFF
    try:
        payload = m.payload.pack(*vals)
    except (struct.error, OverflowError) as exc:
        raise ValueError(f"{m.name}: a value does not fit its wire type ({exc})") from None
    if dialect == "binary":
        body = HEADER.pack(PROTOCOL_VERSION, m.msg_id, seq, t_us) + payload
        crc = crc16(m.schema_bytes, crc16(body))
        return cobs_encode(body + crc.to_bytes(2, "little")) + b"\x00"
    if dialect == "text":
        parts = [m.name, str(seq), str(t_us)]
        for f, v in zip(m.fields, vals):
            if f.wire == "enum":
                parts.append(f.labels[v] if v < len(f.labels) else str(v))
            elif f.wire.startswith("str"):
                parts.append(v.decode("ascii"))
            elif f.wire == "f32":
                parts.append(format(_F32.unpack(_F32.pack(v))[0], ".9g"))
            elif f.is_float:
                parts.append(repr(v))
            else:
                parts.append(str(v))
        body = ",".join(parts).encode("ascii")
        return b"$" + body + b"*" + b"%02X" % _xor(body) + b"\r\n"
    raise ValueError(f"unknown dialect {dialect!r}; use 'binary' or 'text'")


def _xor(data: bytes) -> int:
    x = 0
    for b in data:
        x ^= b
    return x


# ---------------------------------------------------------------- decode one unit

# Outcomes of decoding one frame or line, used by the streaming decoder's counters.
OK, CRC, FRAMING, UNKNOWN, OVERSIZE = range(5)


def decode_frame(stuffed: bytes) -> tuple[int, Message | None, MessageDef | None]:
    """Decode one COBS frame (delimiter removed)."""
    if len(stuffed) > MAX_STUFFED:
        return OVERSIZE, None, None
    raw = cobs_decode(stuffed)
    if raw is None or len(raw) < HEADER.size + 2 or raw[0] != PROTOCOL_VERSION:
        return FRAMING, None, None
    m = BY_ID.get(raw[1])
    if m is None:
        return UNKNOWN, None, None
    if len(raw) != m.frame_size:
        return FRAMING, None, m
    if crc16(m.schema_bytes, crc16(raw[:-2])) != int.from_bytes(raw[-2:], "little"):
        return CRC, None, m
    _, _, seq, t_us = HEADER.unpack_from(raw)
    vals = m.payload.unpack_from(raw, HEADER.size)
    fields = dict(zip(m.field_names, vals)) if m.plain else _python_values(m, vals)
    return OK, Message(m.name, seq, t_us, fields), m


def decode_line(line: bytes) -> tuple[int, Message | None, MessageDef | None]:
    """Decode one text line starting after ``$`` and ending before CR/LF."""
    star = line.rfind(b"*")
    if star < 0 or len(line) - star != 3:
        return FRAMING, None, None
    body = line[:star]
    hh = line[star + 1:]
    if not all(c in _HEX for c in hh):
        return FRAMING, None, None
    want = int(hh, 16)
    if _xor(body) != want:
        return CRC, None, None
    try:
        parts = body.decode("ascii").split(",")
    except UnicodeDecodeError:
        return FRAMING, None, None
    m = CATALOG.get(parts[0])
    if m is None:
        return UNKNOWN, None, None
    if len(parts) != 3 + len(m.fields):
        return FRAMING, None, m
    try:
        seq, t_us = int(parts[1]), int(parts[2])
        fields = {}
        for f, s in zip(m.fields, parts[3:]):
            if f.wire == "enum":
                v: Any = s if s in f.labels else int(s)
            elif f.wire.startswith("str"):
                v = s
            elif f.wire == "f32":
                v = _F32.unpack(_F32.pack(float(s)))[0]
            elif f.is_float:
                v = float(s)
            else:
                v = int(s)
            fields[f.name] = v
        m.payload.pack(*_wire_values(m, fields))  # every value within its wire range
    except (ValueError, OverflowError, struct.error):
        return FRAMING, None, m
    return OK, Message(m.name, seq & 0xFFFF, t_us & 0xFFFFFFFF, fields), m
