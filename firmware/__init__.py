"""The robots' firmware (C, in this folder) as the PC runs it: ``twr.firmware._host`` is the
portable core (``core/``) and the simulated board (``sim/``) compiled for the host with cffi
at install (``build_core.py``), the one module the toolkit's Python calls into C through."""
