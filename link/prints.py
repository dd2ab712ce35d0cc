"""What lab firmware prints before it speaks twr: Serial Plotter, Teleplot and JSON lines.

    p = PrintParser("teleplot")
    for item in p.feed(b">pitch:1234:0.05\\r\\n"):   # Sample or Console
        ...
    detect(first_bytes)                            # "plotter" | "teleplot" | "jsonl" | None

Sans-I/O, like :class:`~twr.link.decoder.Decoder`.  The dialects:

``plotter``   the Arduino Serial Plotter: one sample per line, parts split by spaces, tabs
              or commas, ``label:value`` pairs or bare values (``value1``, ``value2`` …
              unless a header line of labels came first);
``teleplot``  ``>name:value`` or ``>name:timestamp_ms:value``, optional ``§unit`` and
              ``|flags`` (``t``: a text value); several ``t:v`` points split by ``;``;
              any other line is console text;
``jsonl``     one JSON object per line, nested objects (and lists) flattened with ``/``;
              a string ``topic``, ``msg`` or ``type`` key names the channel.

A sample's firmware time comes from a field named ``t_us``/``micros`` (µs),
``t_ms``/``millis`` (ms) or ``t``/``t_s``/``time`` (s), or Teleplot's timestamp.  A line
that does not parse is counted in ``malformed_lines`` and returned as console text; the
first line of a stream may be the tail of a line the PC joined in the middle of, and is
dropped (and counted) when it disagrees with the line after it.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import NamedTuple

PRINT_DIALECTS = ("plotter", "teleplot", "jsonl")
PRINT_NAMES = {"plotter": "Arduino Serial Plotter", "teleplot": "Teleplot", "jsonl": "JSON lines"}
MAX_LINE = 4096  # a longer "line" is noise, not a print
TIME_KEYS = {"t_us": 1, "micros": 1, "us": 1, "t_ms": 1000, "millis": 1000, "ms": 1000,
             "t": 1_000_000, "t_s": 1_000_000, "time": 1_000_000}
CHANNEL_KEYS = ("topic", "msg", "type")
_SPLIT = re.compile(r"[ \t,]+")
_LABEL = re.compile(r"^[A-Za-z_][\w./\-\[\]]*$")
_NAME_BAD = re.compile(r"[^\w./\-]")


class Sample(NamedTuple):
    channel: str          # the message's name under the robot: /<robot>/<channel>
    fields: dict          # name -> float | int | str | bool | None (NaN, ±inf: None)
    device_us: int | None  # the firmware's own time stamp, when the line gives one
    units: dict           # field -> unit (Teleplot's §unit)


class Console(NamedTuple):
    text: str
    malformed: bool       # True: a line of the dialect that did not parse


@dataclass
class PrintStats:
    lines: int = 0
    samples: int = 0
    malformed_lines: int = 0
    console_lines: int = 0
    bytes: int = 0
    by_channel: dict = field(default_factory=dict)

    def as_dict(self, dialect: str) -> dict:
        return {"dialect": dialect, "lines": self.lines, "samples": self.samples,
                "malformed_lines": self.malformed_lines, "console_lines": self.console_lines,
                "bytes": self.bytes, "by_message": dict(self.by_channel), "frames": self.samples,
                "lost": 0, "lost_by_message": {}, "crc_errors": 0, "framing_errors": 0}


def _number(tok: str) -> float | None | bool:
    """float of a printed number (nan/inf allowed); False when it is not one."""
    try:
        v = float(tok)
    except ValueError:
        return False
    return v if math.isfinite(v) else None


def clean_name(name: str) -> str:
    name = _NAME_BAD.sub("_", name.strip()).strip("/")
    return name or "value"


def _time_of(fields: dict) -> int | None:
    for k, scale in TIME_KEYS.items():
        v = fields.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            return int(round(v * scale))
    return None


def _flatten(obj, prefix: str, out: dict) -> None:
    items = obj.items() if isinstance(obj, dict) else enumerate(obj)
    for k, v in items:
        key = f"{prefix}{k}"
        if isinstance(v, (dict, list)):
            _flatten(v, key + "/", out)
        elif isinstance(v, float) and not math.isfinite(v):
            out[key] = None
        else:
            out[key] = v


class PrintParser:
    """``feed(bytes) -> [Sample | Console]``; ``stats`` counts lines, samples and
    ``malformed_lines``."""

    def __init__(self, dialect: str) -> None:
        if dialect not in PRINT_DIALECTS:
            raise ValueError(f"unknown print dialect {dialect!r}; use {', '.join(PRINT_DIALECTS)}")
        self.dialect = dialect
        self.stats = PrintStats()
        self._buf = b""
        self._labels: list[str] | None = None  # plotter header
        self._first: tuple[str, list] | None = None  # the held first line and what it gave
        self._started = False

    def reset_stream(self) -> None:
        """A new connection: the next first line may be partial again."""
        self._buf = b""
        self._first = None
        self._started = False

    def feed(self, data: bytes) -> list:
        self.stats.bytes += len(data)
        buf = self._buf + bytes(data)
        out: list = []
        *lines, rest = buf.split(b"\n")
        if len(rest) > MAX_LINE:  # no newline in sight: junk, not a line
            lines.append(rest)
            rest = b""
        self._buf = rest
        for raw in lines:
            self._line(raw.rstrip(b"\r").decode("utf-8", "replace"), out)
        return out

    # ------------------------------------------------------------------ lines
    def _line(self, text: str, out: list) -> None:
        if not text.strip():
            return
        items = self._parse(text)
        if not self._started:  # hold the first line until the second one says it is whole
            if self._first is None:
                self._first = (text, items)
                return
            first_text, first_items = self._first
            self._started = True
            self._first = None
            if self._agrees(first_items, items):
                self._emit(first_text, first_items, out)
            else:
                self._emit(first_text, None, out)
        self._emit(text, items, out)

    def _agrees(self, first, second) -> bool:
        if first is None:
            return False
        if self.dialect != "plotter" or second is None:
            return True
        a = [s for s in first if isinstance(s, Sample)]
        b = [s for s in second if isinstance(s, Sample)]
        return not a or not b or list(a[0].fields) == list(b[0].fields)

    def _emit(self, text: str, items, out: list) -> None:
        st = self.stats
        st.lines += 1
        if items is None:
            st.malformed_lines += 1
            st.console_lines += 1
            out.append(Console(text, True))
            return
        for it in items:
            if isinstance(it, Sample):
                st.samples += 1
                st.by_channel[it.channel] = st.by_channel.get(it.channel, 0) + 1
            else:
                st.console_lines += 1
            out.append(it)

    def _parse(self, text: str):
        """[Sample | Console] of one line, or None when it is malformed."""
        if self.dialect == "plotter":
            return self._plotter(text)
        if self.dialect == "teleplot":
            return self._teleplot(text)
        return self._jsonl(text)

    def _plotter(self, text: str):
        toks = [t for t in _SPLIT.split(text.strip()) if t]
        if not toks:
            return []
        if all(":" in t for t in toks):
            fields = {}
            for t in toks:
                label, _, val = t.rpartition(":")
                v = _number(val)
                if v is False or not label:
                    return None
                fields[clean_name(label)] = v
            return [Sample("plotter", fields, _time_of(fields), {})]
        values = [_number(t) for t in toks]
        if all(v is not False for v in values):
            labels = self._labels if self._labels and len(self._labels) == len(values) else \
                [f"value{i + 1}" for i in range(len(values))]
            fields = dict(zip(labels, values))
            return [Sample("plotter", fields, _time_of(fields), {})]
        if all(_LABEL.match(t) for t in toks):  # a header line of labels
            self._labels = [clean_name(t) for t in toks]
            return [Console(text, False)]
        return None

    def _teleplot(self, text: str):
        if not text.startswith(">"):
            return [Console(text, False)]
        body, _, flags = text[1:].partition("|")
        body, _, unit = body.partition("§")
        name, sep, rest = body.partition(":")
        name = name.strip()
        if not sep or not name or not rest.strip():
            return None
        is_text = "t" in flags.split(",")
        units = {"value": unit.strip()} if unit.strip() else {}
        samples = []
        for point in rest.split(";"):
            point = point.strip()
            if not point:
                continue
            stamp, _, val = point.partition(":") if ":" in point else ("", "", point)
            t_us = None
            if stamp:
                ts = _number(stamp)
                if ts is False or ts is None:
                    return None
                t_us = int(round(ts * 1000))
            if is_text:
                v = val.strip()
            else:
                v = _number(val)
                if v is False:
                    return None
            samples.append(Sample(clean_name(name), {"value": v}, t_us, units))
        return samples or None

    def _jsonl(self, text: str):
        try:
            obj = json.loads(text)
        except ValueError:
            return None
        if not isinstance(obj, dict):
            return None
        channel = "json"
        for k in CHANNEL_KEYS:
            if isinstance(obj.get(k), str) and obj[k].strip():
                channel = clean_name(obj.pop(k))
                break
        fields: dict = {}
        _flatten(obj, "", fields)
        return [Sample(channel, fields, _time_of(fields), {})]


def detect(data: bytes) -> str | None:
    """The print dialect of the first bytes of a stream, or None: at least three whole
    lines (the first, maybe partial, is skipped), two thirds of them printable text, most
    of which parse in one dialect and give samples."""
    lines = [ln.rstrip(b"\r") for ln in bytes(data).split(b"\n")[1:-1] if ln.strip()]
    if len(lines) < 3:
        return None
    text = [ln.decode("ascii", "replace") for ln in lines]
    printable = sum(ln.isprintable() or "\t" in ln for ln in text)
    if printable * 3 < 2 * len(text):
        return None
    for dialect in ("jsonl", "teleplot", "plotter"):
        p = PrintParser(dialect)
        p._started = True  # the partial first line is already gone
        items = p.feed(b"\n".join(lines) + b"\n")
        samples = sum(isinstance(i, Sample) for i in items)
        if samples and p.stats.malformed_lines * 3 <= len(text) and samples * 2 >= len(text):
            return dialect
    return None


def sample_json(seq: int, s: Sample, device_us: int | None) -> bytes:
    """The logged message: ``{"seq", "t_us" (the firmware's, unwrapped; null without
    one), <fields>}``, strict JSON."""
    doc = {"seq": seq, "t_us": device_us, **s.fields}
    return json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()


def _kind(v) -> str:
    return "boolean" if isinstance(v, bool) else "string" if isinstance(v, str) else "number"


def field_key(s: Sample) -> tuple:
    """What identifies a sample's channel: its name and its fields' names and JSON types
    (a new key is a new channel)."""
    return s.channel, tuple((k, _kind(v)) for k, v in s.fields.items())


def schema_of(robot: str, s: Sample) -> dict:
    """The JSON schema of a sample's field set."""
    props: dict = {"seq": {"type": "integer"},
                   "t_us": {"type": ["integer", "null"],
                            "description": "the firmware's time stamp [us], unwrapped"}}
    for k, v in s.fields.items():
        props[k] = {"type": [_kind(v), "null"]}
        if k in s.units:
            props[k]["description"] = f"[{s.units[k]}]"
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": f"{robot}.{s.channel}", "type": "object", "properties": props}
