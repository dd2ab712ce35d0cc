"""The firmware's core for the host, as the Python module ``twr.models._core`` (cffi, API
mode): ``pip install .`` compiles it with the platform's C compiler (setup.py's
``cffi_modules``).  The declarations are the core's own headers."""

import re
from pathlib import Path

from cffi import FFI

CORE = Path(__file__).resolve().parent / "core"
HEADERS = ("twr_laws.h", "twr_mahony.h", "twr_imu.h", "twr_runtime.h")
SOURCES = ("twr_laws.c", "twr_mahony.c", "twr_imu.c", "twr_runtime.c")


def _declarations() -> str:
    """The headers less their preprocessor lines, but for integer constants (cdef's own)."""
    text = "\n".join((CORE / h).read_text() for h in HEADERS)
    return "\n".join(line for line in text.splitlines()
                     if not line.lstrip().startswith("#") or re.match(r"#define \w+ \d+\s*$", line))


ffibuilder = FFI()
ffibuilder.cdef(_declarations())
ffibuilder.set_source(
    "twr.models._core",
    "".join(f'#include "{h}"\n' for h in HEADERS),
    sources=[str((CORE / s).relative_to(Path.cwd())) if (CORE / s).is_relative_to(Path.cwd())
             else str(CORE / s) for s in SOURCES],
    include_dirs=[str(CORE)],
    extra_compile_args=["-std=c99", "-O2"],
    libraries=["m"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
