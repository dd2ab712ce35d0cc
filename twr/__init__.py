"""twr — the PC side of small two-wheeled robots.

The packages are the public API (``import twr.link``, ``from twr.calibrate import Mahony``,
``from twr.identify import identify_recording``, ``twr.models``, ``twr.design``,
``twr.sim_devices``); this root holds only the command: :mod:`twr.cli` (one module per
command group, each imported only when chosen), ``python -m twr`` and ``python -m
twr.fuzz``.  Importing it imports nothing else.

In a checkout the packages' folders sit beside this one and only the install maps them
under ``twr``: work on a checkout through ``pip install -e .``.
"""

import os as _os

# The toolkit's linear algebra is small (3x3 models, short fits): OpenBLAS's worker threads
# would only spin, about 0.2 s of CPU at every start of a process that imports numpy, and
# steal a core from a live log.  A user who wants them sets the variable before importing.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
