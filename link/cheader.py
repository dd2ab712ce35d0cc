"""Generate ``firmware/twr_link.h`` from the catalog.

``python -m twr.link.cheader [OUT]`` writes the header (default
``firmware/twr_link.h``); ``--check`` exits 1 when the file on disk is stale.
The header is C99, depends only on the C standard library and is shared by the
Arduino Due and STM32F407 firmware.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .catalog import CATALOG, MAX_FRAME, PROTOCOL_VERSION, Field, MessageDef

DEFAULT_PATH = Path("firmware") / "twr_link.h"  # run from the repository's root

_PRELUDE = r"""/*
 * twr_link.h -- the twr telemetry protocol for the firmware side.
 * GENERATED from link/catalog.py by `python -m twr.link.cheader`; do not edit.
 *
 * Binary frame (little-endian) before COBS stuffing:
 *   version u8 | msg_id u8 | seq u16 | t_us u32 | payload | crc u16
 * crc = CRC-16/CCITT-FALSE over every byte before it followed by the message's
 * schema byte (not transmitted).  The stuffed frame ends with 0x00.
 * Text line: $<name>,<seq>,<t_us>,<fields...>*HHHH\r\n, HHHH = CRC-16/CCITT-FALSE
 * of the bytes between '$' and '*', upper-case hex.
 *
 * C99, no dependency beyond the C standard library.
 */
#ifndef TWR_LINK_H
#define TWR_LINK_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define TWR_PROTOCOL_VERSION %(version)d
#define TWR_MAX_FRAME %(max_frame)d
/* worst-case stuffed size of one frame, delimiter included */
#define TWR_MAX_ENCODED (TWR_MAX_FRAME + TWR_MAX_FRAME / 254 + 2)
#define TWR_MAX_LINE 1024

static inline uint16_t twr_crc16(uint16_t crc, const uint8_t *p, size_t n)
{
    while (n--) {
        crc ^= (uint16_t)(*p++) << 8;
        for (int b = 0; b < 8; b++)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

/* COBS-stuff n bytes of in into out and append the 0x00 delimiter.
 * out must hold n + n / 254 + 2 bytes.  Returns the bytes written. */
static inline size_t twr_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code; code_at = o++; code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) { out[code_at] = code; code_at = o++; code = 1; }
        }
    }
    out[code_at] = code;
    out[o++] = 0;
    return o;
}

/* Undo COBS on one frame (delimiter excluded).  Returns the unstuffed length,
 * or 0 when in is not valid COBS or does not fit in cap bytes. */
static inline size_t twr_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    size_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0 || i + code > n) return 0;
        for (size_t k = 1; k < code; k++) { if (o >= cap) return 0; out[o++] = in[i + k]; }
        i += code;
        if (code != 0xFF && i < n) { if (o >= cap) return 0; out[o++] = 0; }
    }
    return o;
}

static inline void twr_put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void twr_put_u32(uint8_t *p, uint32_t v) { for (int k = 0; k < 4; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static inline void twr_put_u64(uint8_t *p, uint64_t v) { for (int k = 0; k < 8; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static inline void twr_put_f32(uint8_t *p, float v) { uint32_t u; memcpy(&u, &v, 4); twr_put_u32(p, u); }
static inline void twr_put_f64(uint8_t *p, double v) { uint64_t u; memcpy(&u, &v, 8); twr_put_u64(p, u); }
static inline uint16_t twr_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t twr_get_u32(const uint8_t *p) { uint32_t v = 0; for (int k = 3; k >= 0; k--) v = (v << 8) | p[k]; return v; }
static inline uint64_t twr_get_u64(const uint8_t *p) { uint64_t v = 0; for (int k = 7; k >= 0; k--) v = (v << 8) | p[k]; return v; }
static inline float twr_get_f32(const uint8_t *p) { uint32_t u = twr_get_u32(p); float v; memcpy(&v, &u, 4); return v; }
static inline double twr_get_f64(const uint8_t *p) { uint64_t u = twr_get_u64(p); double v; memcpy(&v, &u, 8); return v; }

/* Finish a text line: out holds "$body" of length n; append "*HHHH\r\n" and a NUL.
 * Returns the line length, or -1 when cap is too small. */
static inline int twr_text_finish(char *out, size_t cap, int n)
{
    static const char hex[] = "0123456789ABCDEF";
    if (n < 1 || (size_t)n + 8 > cap) return -1;
    uint16_t c = twr_crc16(0xFFFFu, (const uint8_t *)out + 1, (size_t)(n - 1));
    out[n] = '*';
    for (int k = 0; k < 4; k++) out[n + 1 + k] = hex[(c >> (12 - 4 * k)) & 15];
    out[n + 5] = '\r'; out[n + 6] = '\n'; out[n + 7] = 0;
    return n + 7;
}

static inline const char *twr_label(const char *const *labels, unsigned count, unsigned v)
{
    return v < count ? labels[v] : "?";
}

/* Check one unstuffed frame: returns its msg_id when version, length and CRC
 * are right for a known message, -1 otherwise. */
static inline int twr_check_frame(const uint8_t *raw, size_t n);
"""

_C_STORE = {"u8": "uint8_t", "i8": "int8_t", "u16": "uint16_t", "i16": "int16_t",
            "u32": "uint32_t", "i32": "int32_t", "u64": "uint64_t", "f32": "float", "f64": "double"}


def _c_member(f: Field) -> str:
    if f.wire == "enum":
        return f"    uint8_t {f.name};  /* {f.meaning}: TWR_*_{f.name.upper()}_* */"
    if f.wire.startswith("str"):
        return f"    char {f.name}[{f.str_len}];  /* {f.meaning}, NUL-padded */"
    return f"    {_C_STORE[f.wire]} {f.name};  /* {f.meaning} [{f.unit}] */"


def _pack_stmt(f: Field) -> tuple[str, int]:
    """C statement storing field f at raw + i, and its size."""
    if f.wire == "enum" or f.wire in ("u8", "i8"):
        return f"raw[i] = (uint8_t)m->{f.name};", 1
    if f.wire.startswith("str"):
        return f"memcpy(raw + i, m->{f.name}, {f.str_len});", f.str_len
    size = {"u16": 2, "i16": 2, "u32": 4, "i32": 4, "u64": 8, "f32": 4, "f64": 8}[f.wire]
    put = {"u16": "u16", "i16": "u16", "u32": "u32", "i32": "u32", "u64": "u64",
           "f32": "f32", "f64": "f64"}[f.wire]
    cast = {"i16": "(uint16_t)", "i32": "(uint32_t)"}.get(f.wire, "")
    return f"twr_put_{put}(raw + i, {cast}m->{f.name});", size


def _unpack_stmt(f: Field) -> str:
    if f.wire == "enum" or f.wire == "u8":
        return f"m->{f.name} = raw[i];"
    if f.wire == "i8":
        return f"m->{f.name} = (int8_t)raw[i];"
    if f.wire.startswith("str"):
        return f"memcpy(m->{f.name}, raw + i, {f.str_len});"
    get = {"u16": "u16", "i16": "u16", "u32": "u32", "i32": "u32", "u64": "u64",
           "f32": "f32", "f64": "f64"}[f.wire]
    return f"m->{f.name} = ({_C_STORE[f.wire]})twr_get_{get}(raw + i);"


_INT_FMT = {"u8": ("%u", "unsigned"), "u16": ("%u", "unsigned"), "i8": ("%d", "int"),
            "i16": ("%d", "int"), "u32": ("%lu", "unsigned long"), "i32": ("%ld", "long"),
            "u64": ("%llu", "unsigned long long")}


def _text_fmt(m: MessageDef, f: Field) -> tuple[str, str]:
    """printf conversion and argument of field f in the text dialect."""
    if f.wire == "enum":
        up = f"{m.name}_{f.name}".upper()
        return "%s", f"twr_label(TWR_{up}_LABELS, {len(f.labels)}u, m->{f.name})"
    if f.wire.startswith("str"):
        return "%.*s", f"{f.str_len}, m->{f.name}"
    if f.is_float:
        return "%.9g", f"(double)m->{f.name}"
    conv, ctype = _INT_FMT[f.wire]
    return conv, f"({ctype})m->{f.name}"


def _message(m: MessageDef) -> str:
    up = m.name.upper()
    lines = [f"/* ---- {m.name} (0x{m.msg_id:02x}, {m.direction}): {m.doc} */",
             f"#define TWR_ID_{up} 0x{m.msg_id:02x}",
             f"#define TWR_SIZE_{up} {m.frame_size}  /* unstuffed frame bytes */",
             f"#define TWR_SCHEMA_{up} 0x{m.schema_byte:02x}"]
    for f in m.fields:
        if f.wire == "enum":
            fu = f"{up}_{f.name.upper()}"
            for k, label in enumerate(f.labels):
                lines.append(f"#define TWR_{fu}_{label.upper().replace('-', '_')} {k}")
            labels = ", ".join(f'"{label}"' for label in f.labels)
            lines.append(f"static const char *const TWR_{fu}_LABELS[] = {{{labels}}};")
    lines.append("typedef struct {")
    lines += [_c_member(f) for f in m.fields]
    lines.append(f"}} twr_{m.name}_t;")
    # pack
    body, i = [], 8
    for f in m.fields:
        stmt, size = _pack_stmt(f)
        body.append(f"    {stmt} i += {size};")
        i += size
    lines += [
        "/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */",
        f"static inline size_t twr_pack_{m.name}(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_{m.name}_t *m)",
        "{",
        f"    uint8_t raw[TWR_SIZE_{up}];",
        "    size_t i = 8;",
        f"    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_{up};",
        "    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);",
        *body,
        f"    uint8_t extra = TWR_SCHEMA_{up};",
        "    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));",
        "    return twr_cobs_encode(raw, i + 2, out);",
        "}",
    ]
    # unpack
    body = []
    for f in m.fields:
        _, size = _pack_stmt(f)
        body.append(f"    {_unpack_stmt(f)} i += {size};")
    lines += [
        "/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */",
        f"static inline void twr_unpack_{m.name}(const uint8_t *raw, twr_{m.name}_t *m)",
        "{",
        "    size_t i = 8;",
        *body,
        "    (void)i;",
        "}",
    ]
    # text
    fmts, args = zip(*(_text_fmt(m, f) for f in m.fields)) if m.fields else ((), ())
    fmt = ",".join((f"${m.name}", "%u", "%lu") + fmts)
    lines += [
        "/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */",
        f"static inline int twr_text_{m.name}(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_{m.name}_t *m)",
        "{",
        f"    int n = snprintf(out, cap, \"{fmt}\", (unsigned)seq, (unsigned long)t_us, {', '.join(args)});",
        "    if (n < 0 || (size_t)n >= cap) return -1;",
        "    return twr_text_finish(out, cap, n);",
        "}",
        "",
    ]
    return "\n".join(lines)


def render() -> str:
    parts = [_PRELUDE % {"version": PROTOCOL_VERSION, "max_frame": MAX_FRAME}]
    parts += [_message(m) for m in CATALOG.values()]
    cases = "\n".join(
        f"    case TWR_ID_{m.name.upper()}: size = TWR_SIZE_{m.name.upper()}; "
        f"extra = TWR_SCHEMA_{m.name.upper()}; break;" for m in CATALOG.values())
    parts.append(f"""static inline int twr_check_frame(const uint8_t *raw, size_t n)
{{
    size_t size;
    uint8_t extra;
    if (n < 10 || raw[0] != TWR_PROTOCOL_VERSION) return -1;
    switch (raw[1]) {{
{cases}
    default: return -1;
    }}
    if (n != size) return -1;
    if (twr_crc16(twr_crc16(0xFFFF, raw, n - 2), &extra, 1) != twr_get_u16(raw + n - 2)) return -1;
    return raw[1];
}}

#endif /* TWR_LINK_H */
""")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    unknown = [a for a in argv if a.startswith("-") and a != "--check"]
    if unknown or len([a for a in argv if not a.startswith("-")]) > 1:
        print(f"usage: python -m twr.link.cheader [--check] [FILE.h] (default {DEFAULT_PATH}); "
              f"{'unknown option ' + unknown[0] if unknown else 'one file at most'}", file=sys.stderr)
        return 0 if unknown == ["--help"] or unknown == ["-h"] else 2
    check = "--check" in argv
    paths = [a for a in argv if a != "--check"]
    path = Path(paths[0]) if paths else DEFAULT_PATH
    text = render()
    if check:
        if not path.exists() or path.read_text() != text:
            print(f"{path} is stale; regenerate it with `python -m twr.link.cheader`", file=sys.stderr)
            return 1
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
