"""Hypothesis strategies derived from the catalog."""

import struct

from hypothesis import strategies as st
from twr.link.catalog import CATALOG

_INT = {"u8": (0, 2**8 - 1), "i8": (-2**7, 2**7 - 1), "u16": (0, 2**16 - 1),
        "i16": (-2**15, 2**15 - 1), "u32": (0, 2**32 - 1), "i32": (-2**31, 2**31 - 1),
        "u64": (0, 2**64 - 1)}
_STR_CHARS = "".join(chr(c) for c in range(0x20, 0x7F) if chr(c) not in ",*$")


def field_value(f):
    if f.wire == "enum":
        return st.sampled_from(f.labels)
    if f.wire.startswith("str"):
        return st.text(_STR_CHARS, max_size=f.str_len)
    if f.wire == "f32":
        return st.floats(width=32, allow_nan=False)
    if f.wire == "f64":
        return st.floats(allow_nan=False)
    lo, hi = _INT[f.wire]
    return st.integers(lo, hi)


@st.composite
def messages(draw, names=tuple(CATALOG)):
    name = draw(st.sampled_from(names))
    m = CATALOG[name]
    fields = {f.name: draw(field_value(f)) for f in m.fields}
    seq = draw(st.integers(0, 0xFFFF))
    t_us = draw(st.integers(0, 0xFFFFFFFF))
    return name, fields, seq, t_us


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]
