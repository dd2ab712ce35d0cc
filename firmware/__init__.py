"""The robots' firmware (C, in this folder) as the PC runs it: ``twr.firmware._host`` is the
portable core (``core/``) and the simulated board (``sim/``) compiled for the host with cffi
at install (``build_core.py``), the one module the toolkit's Python calls into C through."""

from pathlib import Path as _Path


def missing_core() -> str | None:
    """Why the compiled core is absent (None: it is here): the install's reason, or the
    import's error."""
    try:
        from . import _host  # noqa: F401
    except ImportError as e:
        note = _Path(__file__).with_name("_host_missing.txt")
        return note.read_text().strip() if note.exists() else str(e)
    return None


CORE_HOWTO = ("install a C compiler (Debian: apt-get install gcc python3-dev; Windows: the Visual Studio Build "
              "Tools) and reinstall (pip install --force-reinstall --no-deps twr-toolkit), or install a "
              "published wheel, which carries it")
