"""Generate ``firmware/twr_link.h`` from the catalog.

``python -m twr.link.cheader [OUT]`` writes the header (default
``firmware/twr_link.h``); ``--check`` exits 1 when the file on disk is stale.
The header is C99, depends only on the C standard library and is shared by the
Arduino Due and STM32F407 firmware.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .cprelude import NUMBERS, PRELUDE
from .catalog import CATALOG, CONTROL_LAWS, CONTROLLERS, LAWS, MAX_FRAME, PROTOCOL_VERSION, ROBOTS, Field, MessageDef

DEFAULT_PATH = Path("firmware") / "twr_link.h"  # run from the repository's root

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


def _text_stmt(m: MessageDef, f: Field) -> str:
    """C statement appending field f in the text dialect (Python's encoder's spelling)."""
    if f.wire == "enum":
        up = f"{m.name}_{f.name}".upper()
        return f"twr_w_enum(&w, TWR_{up}_LABELS, {len(f.labels)}u, m->{f.name});"
    if f.wire.startswith("str"):
        return f"twr_w_str(&w, m->{f.name}, {f.str_len});"
    if f.wire == "f32":
        return f"twr_w_f32(&w, m->{f.name});"
    if f.wire == "f64":
        raise ValueError(f"{m.name}.{f.name}: the firmware writes no f64 in text (Python's repr)")
    if f.wire.startswith("u"):
        return f"twr_w_u64(&w, (uint64_t)m->{f.name});"
    return f"twr_w_i64(&w, (int64_t)m->{f.name});"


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
    lines += [
        "/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */",
        f"static inline int twr_text_{m.name}(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_{m.name}_t *m)",
        "{",
        "    twr_writer_t w = {out, cap, 0, 1};",
        f"    twr_w_str(&w, \"${m.name},\", 64); twr_w_u64(&w, seq); twr_w_char(&w, ','); twr_w_u64(&w, t_us);",
        *(f"    twr_w_char(&w, ','); {_text_stmt(m, f)}" for f in m.fields),
        "    if (!w.ok) return -1;",
        "    (void)m;",
        "    return twr_text_finish(out, cap, (int)w.n);",
        "}",
        "",
    ]
    return "\n".join(lines)


def _int_range(f: Field) -> tuple[str, str]:
    bits = int(f.wire[1:])
    if f.wire[0] == "u":
        return "0", f"{(1 << bits) - 1}ULL"
    return f"{-(1 << (bits - 1))}LL", f"{(1 << (bits - 1)) - 1}ULL"


def _parse_stmt(m: MessageDef, f: Field, k: int) -> str:
    """C condition that is true when token k parses into field f of c->u.<m.name>."""
    dst = f"c->u.{m.name}.{f.name}"
    tok = f"line + at[{k}], len[{k}]"
    if f.wire == "enum":
        return f"twr_token_enum({tok}, TWR_{m.name.upper()}_{f.name.upper()}_LABELS, {len(f.labels)}u, &{dst})"
    if f.wire.startswith("str"):
        return f"twr_token_str({tok}, {dst}, {f.str_len})"
    if f.wire == "f32":
        return f"twr_token_f32({tok}, &{dst})"
    if f.wire == "u64":
        return f"twr_token_u64({tok}, &{dst})"
    lo, hi = _int_range(f)
    return f"(twr_token_int({tok}, {lo}, {hi}, &x) && (({dst} = ({_C_STORE[f.wire]})x), 1))"


def _value_stmt(m: MessageDef, f: Field, k: int) -> str:
    return f"m.{m.name}.{f.name} = ({'uint8_t' if f.wire == 'enum' else _C_STORE[f.wire]})v[{k}];"


def _tables() -> str:
    """Message index and names, the laws, the received-command union and its binary unpacking."""
    msgs = list(CATALOG.values())
    commands = [m for m in msgs if m.direction == "pc->device"]
    idx = "\n".join(f"    case TWR_ID_{m.name.upper()}: return {k};" for k, m in enumerate(msgs))
    names = ", ".join(f'"{m.name}"' for m in msgs)
    ids = ", ".join(f"TWR_ID_{m.name.upper()}" for m in msgs)
    nfields = ", ".join(str(len(m.fields)) for m in msgs)
    union = "\n".join(f"        twr_{m.name}_t {m.name};" for m in commands)
    unpack = "\n".join(f"    case TWR_ID_{m.name.upper()}: twr_unpack_{m.name}(raw, &c->u.{m.name}); break;"
                       for m in commands)
    max_fields = max(len(m.fields) for m in msgs)
    laws = ",\n".join(f"    {{{CONTROL_LAWS.index(w.law)}, {ROBOTS.index(w.robot)}, "
                       f"{CONTROLLERS.index(w.gains) if w.gains else 255}}}" for w in LAWS)
    sizes = sorted({m.frame_size + 1 for m in msgs})
    return f"""/* ---- the stuffed sizes (delimiter excluded) of every catalog frame, ascending */
#define TWR_STUFFED_SIZE_COUNT {len(sizes)}
static const uint16_t TWR_STUFFED_SIZES[TWR_STUFFED_SIZE_COUNT] = {{{", ".join(map(str, sizes))}}};

/* ---- which robot runs which law (set_mode's controller) with which gains
 * (set_gains' controller, 255: none settable): catalog.LAWS */
#define TWR_LAW_COUNT {len(LAWS)}
static const uint8_t TWR_LAWS[TWR_LAW_COUNT][3] = {{
{laws}
}};

/* ---- every message: a dense index, names, field counts */
#define TWR_MESSAGE_COUNT {len(msgs)}
#define TWR_MAX_FIELDS {max_fields}
static const char *const TWR_MESSAGE_NAMES[TWR_MESSAGE_COUNT] = {{{names}}};
static const uint8_t TWR_MESSAGE_IDS[TWR_MESSAGE_COUNT] = {{{ids}}};
static const uint8_t TWR_MESSAGE_FIELDS[TWR_MESSAGE_COUNT] = {{{nfields}}};
/* 0 .. TWR_MESSAGE_COUNT - 1 for a catalog id, -1 otherwise */
static inline int twr_message_index(unsigned id)
{{
    switch (id) {{
{idx}
    default: return -1;
    }}
}}

/* ---- a command the device received, in either dialect */
typedef struct twr_command {{
    uint8_t id;
    uint16_t seq;
    uint32_t t_us;
    union {{
{union}
    }} u;
}} twr_command_t;

/* The command in an unstuffed frame twr_check_frame() accepted as id: 1, or 0 when
 * id is a device's message (not a command). */
static inline int twr_unpack_command(const uint8_t *raw, int id, twr_command_t *c)
{{
    switch (id) {{
{unpack}
    default: return 0;
    }}
    c->id = (uint8_t)id; c->seq = twr_get_u16(raw + 2); c->t_us = twr_get_u32(raw + 4);
    return 1;
}}
"""


_PARSE_LINE_HEAD = r"""/* One text line, the bytes after '$' and before CR LF: the command's id, or
 * TWR_RX_IGNORED for a valid line of a device's message, or TWR_RX_FRAMING,
 * TWR_RX_UNKNOWN, TWR_RX_CRC.  A line checked by the older firmware's 8-bit XOR
 * (*HH) is taken only while weak is 1 (no CRC-16 line seen yet), as Python's decoder
 * does; *weak tells which check the line carried (1: XOR). */
static inline int twr_parse_line(const char *line, size_t n, twr_command_t *c, int *weak)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t at[TWR_MAX_FIELDS + 3], len[TWR_MAX_FIELDS + 3], count = 0, start = 0;
    long long x = 0;
    int ok, allow_weak = *weak;
    size_t digits = n >= 5 && line[n - 5] == '*' ? 4 : n >= 3 && line[n - 3] == '*' ? 2 : 0;
    if (digits == 0) return TWR_RX_FRAMING;
    *weak = digits == 2;
    uint16_t want = 0;
    for (size_t k = n - digits; k < n; k++) {
        const char *h = memchr(hex, line[k], 16);
        if (h == NULL || line[k] == 0) return TWR_RX_FRAMING;
        want = (uint16_t)((want << 4) | (uint16_t)(h - hex));
    }
    n -= digits + 1;
    if (digits == 4) {
        if (twr_crc16(0xFFFF, (const uint8_t *)line, n) != want) return TWR_RX_CRC;
    } else {
        uint8_t xor8 = 0;
        for (size_t k = 0; k < n; k++) xor8 ^= (uint8_t)line[k];
        if (!allow_weak || xor8 != want) return TWR_RX_CRC;
    }
    for (size_t k = 0; k <= n; k++) {
        if (k < n && (unsigned char)line[k] > 127) return TWR_RX_FRAMING;
        if (k == n || line[k] == ',') {
            if (count == TWR_MAX_FIELDS + 3) return TWR_RX_FRAMING;
            at[count] = start; len[count] = k - start; count++; start = k + 1;
        }
    }
    int i = -1;
    for (int k = 0; k < TWR_MESSAGE_COUNT; k++)
        if (strlen(TWR_MESSAGE_NAMES[k]) == len[0] && memcmp(TWR_MESSAGE_NAMES[k], line, len[0]) == 0) { i = k; break; }
    if (i < 0) return TWR_RX_UNKNOWN;
    if (count != 3u + TWR_MESSAGE_FIELDS[i]) return TWR_RX_FRAMING;
    long long seq, t_us;
    if (!twr_token_int(line + at[1], len[1], -0x7FFFFFFFLL, 0xFFFFFFFFFFFFULL, &seq) ||
        !twr_token_int(line + at[2], len[2], -0x7FFFFFFFLL, 0xFFFFFFFFFFFFULL, &t_us)) return TWR_RX_FRAMING;
"""


def _parse_line() -> str:
    """The text-line parser: its fixed head, then each command's fields."""
    parse = []
    for m in CATALOG.values():
        if m.direction != "pc->device":
            continue
        conds = " &&\n            ".join(_parse_stmt(m, f, 3 + k) for k, f in enumerate(m.fields)) or "1"
        parse.append(f"    case TWR_ID_{m.name.upper()}:\n        ok = {conds};\n        break;")
    parse = "\n".join(parse)
    return _PARSE_LINE_HEAD + f"""    switch (TWR_MESSAGE_IDS[i]) {{
{parse}
    default:
        return TWR_RX_IGNORED;
    }}
    if (!ok) return TWR_RX_FRAMING;
    c->id = TWR_MESSAGE_IDS[i];
    c->seq = (uint16_t)((unsigned long long)seq & 0xFFFFu);
    c->t_us = (uint32_t)((unsigned long long)t_us & 0xFFFFFFFFu);
    return c->id;
}}

"""


def _encode_values() -> str:
    """Encoding any device message without a string field from its values in catalog order."""
    plain = [m for m in CATALOG.values()
             if m.direction == "device->pc" and not any(f.wire.startswith("str") for f in m.fields)]
    vunion = "\n".join(f"        twr_{m.name}_t {m.name};" for m in plain)
    values = []
    for m in plain:
        fill = " ".join(_value_stmt(m, f, k) for k, f in enumerate(m.fields))
        values.append(f"    case TWR_ID_{m.name.upper()}: {fill}\n"
                      f"        return text ? twr_text_len(twr_text_{m.name}((char *)out, cap, seq, t_us, &m.{m.name}))\n"
                      f"                    : twr_pack_{m.name}(out, seq, t_us, &m.{m.name});")
    values = "\n".join(values)
    return f"""static inline size_t twr_text_len(int n) {{ return n < 0 ? 0 : (size_t)n; }}

/* Encode a device's message from its field values in catalog order (enums by
 * number; messages with a string field are not covered): a frame (text 0) or a
 * line (text 1) into out.  Returns its length, 0 when out is too small or id is
 * not covered.  A frame needs TWR_MAX_ENCODED bytes. */
static inline size_t twr_encode_values(int text, unsigned id, uint16_t seq, uint32_t t_us,
                                       const double *v, uint8_t *out, size_t cap)
{{
    union {{
{vunion}
    }} m;
    if (!text && cap < TWR_MAX_ENCODED) return 0;
    switch (id) {{
{values}
    default: return 0;
    }}
}}
"""


def render() -> str:
    parts = [PRELUDE % {"version": PROTOCOL_VERSION, "max_frame": MAX_FRAME}, NUMBERS]
    parts += [_message(m) for m in CATALOG.values()]
    cases = "\n".join(
        f"    case TWR_ID_{m.name.upper()}: size = TWR_SIZE_{m.name.upper()}; "
        f"extra = TWR_SCHEMA_{m.name.upper()}; break;" for m in CATALOG.values())
    parts.append(f"""static inline int twr_check_frame(const uint8_t *raw, size_t n)
{{
    size_t size;
    uint8_t extra;
    if (n < 10 || raw[0] != TWR_PROTOCOL_VERSION) return TWR_RX_FRAMING;
    switch (raw[1]) {{
{cases}
    default: return TWR_RX_UNKNOWN;
    }}
    if (n != size) return TWR_RX_FRAMING;
    if (twr_crc16(twr_crc16(0xFFFF, raw, n - 2), &extra, 1) != twr_get_u16(raw + n - 2)) return TWR_RX_CRC;
    return raw[1];
}}

{_tables()}
{_parse_line()}{_encode_values()}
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
