"""The generated C header: up to date, compiles as C99, and speaks byte for byte like Python."""

import shutil
import subprocess

import pytest
from conftest import ROOT
from twr.link import cheader
from twr.link.catalog import CATALOG
from twr.link.catalog import example_fields

from twr import link

CC = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc or clang) on PATH")


def test_header_is_up_to_date():
    assert cheader.main(["--check", str(ROOT / "firmware" / "twr_link.h")]) == 0, "run `python -m twr.link.cheader` and commit firmware/twr_link.h"


def _c_value(f, v):
    if f.wire == "enum":
        return str(f.labels.index(v))
    if f.wire.startswith("str"):
        return "{" + ", ".join(f"'{c}'" for c in v) + "}" if v else "{0}"
    if f.is_float:
        return repr(float(v)) + ("f" if f.wire == "f32" else "")
    return f"{v}" + ("ULL" if f.wire == "u64" else "")


def _program(rounds):
    lines = ['#include <stdio.h>', '#include "twr_link.h"', "int main(void) {",
             "  uint8_t out[TWR_MAX_ENCODED]; char line[TWR_MAX_LINE]; size_t n; int k;"]
    for i in range(rounds):
        for name, m in CATALOG.items():
            vals = example_fields(name, i)
            init = ", ".join(f".{f.name} = {_c_value(f, vals[f.name])}" for f in m.fields)
            lines += [f"  {{ twr_{name}_t m = {{ {init} }};",
                      f"    n = twr_pack_{name}(out, {i}, {1000 * i + 7}u, &m); fwrite(out, 1, n, stdout);",
                      f"    k = twr_text_{name}(line, sizeof line, {i}, {1000 * i + 7}u, &m);",
                      "    if (k < 0) { return 1; }", "    fwrite(line, 1, (size_t)k, stdout); }"]
    lines += ["  return 0;", "}"]
    return "\n".join(lines)


# reads frames from stdin, checks and unpacks each, packs it again: must give the same bytes
_ECHO = r'''#include <stdio.h>
#include "twr_link.h"
int main(void) {
    uint8_t enc[TWR_MAX_ENCODED], raw[TWR_MAX_FRAME], out[TWR_MAX_ENCODED];
    size_t n = 0; int c;
    while ((c = getchar()) != EOF) {
        if (c != 0) { if (n < sizeof enc) enc[n++] = (uint8_t)c; continue; }
        size_t len = twr_cobs_decode(enc, n, raw, sizeof raw);
        n = 0;
        int id = twr_check_frame(raw, len);
        if (id < 0) { fputs("reject\n", stderr); continue; }
        uint16_t seq = twr_get_u16(raw + 2); uint32_t t = twr_get_u32(raw + 4);
        size_t m = 0;
        switch (id) {
%s
        }
        fwrite(out, 1, m, stdout);
    }
    return 0;
}
'''


def _compile(tmp_path, source, name):
    src = tmp_path / f"{name}.c"
    src.write_text(source)
    exe = tmp_path / name
    r = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O1",
                        f"-I{ROOT / 'firmware'}", str(src), "-o", str(exe)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


@needs_cc
def test_c_frames_equal_python_frames(tmp_path):
    exe = _compile(tmp_path, _program(3), "emit")
    out = subprocess.run([str(exe)], capture_output=True, check=True).stdout
    want = b"".join(link.encode(name, example_fields(name, i), seq=i, t_us=1000 * i + 7, dialect=d)
                    for i in range(3) for name in CATALOG for d in ("binary", "text"))
    assert out == want
    dec = link.Decoder("binary")
    assert dec.stats["crc_errors"] == 0
    assert len(dec.feed(out)) == 3 * len(CATALOG)


@needs_cc
def test_c_unpacks_python_frames(tmp_path):
    cases = "\n".join(
        f"        case TWR_ID_{n.upper()}: {{ twr_{n}_t v; twr_unpack_{n}(raw, &v); "
        f"m = twr_pack_{n}(out, seq, t, &v); break; }}" for n in CATALOG)
    exe = _compile(tmp_path, _ECHO % cases, "echo")
    frames = b"".join(link.encode(n, example_fields(n, i), seq=i, t_us=i) for i in range(4) for n in CATALOG)
    bad = bytearray(link.encode("motor", example_fields("motor")))
    bad[5] ^= 0x40 if bad[5] == 0x80 else 0x80  # stays non-zero: one frame, bad CRC
    r = subprocess.run([str(exe)], input=frames + bytes(bad), capture_output=True, check=True)
    assert r.stdout == frames
    assert r.stderr == b"reject\n"


def test_the_generator_takes_no_option_for_a_file_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cheader.main(["--help"]) == 0 and cheader.main(["--bogus"]) == 2
    assert "usage: python -m twr.link.cheader" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a file named --help
