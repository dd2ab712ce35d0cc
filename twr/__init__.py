"""twr — the PC side of small two-wheeled robots.

The packages are the public API (``import twr.link``, ``from twr.calibrate import Mahony``,
``from twr.identify import identify_recording``, ``twr.models``, ``twr.sim_devices``); this
root holds only what belongs to none of them: the ``twr`` command (:mod:`twr.cli`,
:mod:`twr.demo`), the user-error type (:mod:`twr.common.errors`) and the file helpers
(:mod:`twr.common.files`).  Importing it imports nothing else.

In a checkout the packages' folders sit beside this one and only the install maps them
under ``twr``: work on a checkout through ``pip install -e .``.
"""
