"""twr — the PC side of small two-wheeled robots.

The packages are the public API (``import twr.link``, ``from twr.calibrate import Mahony``,
``from twr.identify import identify_recording``, ``twr.sim_devices``); this root holds only
what belongs to none of them: the ``twr`` command (:mod:`twr.cli`, :mod:`twr.demo`), the
user-error type (:mod:`twr.errors`) and the file helpers (:mod:`twr.files`).  Importing it
imports nothing else.
"""

import os as _os

# In a source checkout the packages sit beside this folder (link/, calibrate/, identify/,
# sim_devices/) and are mapped under twr only when installed; so that `python -m twr` and
# the tests also run from the checkout's root, look for subpackages there too.
_root = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if _os.path.isfile(_os.path.join(_root, "pyproject.toml")) and \
        _os.path.isfile(_os.path.join(_root, "link", "catalog.py")):
    __path__.append(_root)
