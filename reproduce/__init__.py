"""The thesis's experiments (``twr reproduce thesis``) on the virtual robots, in one report.

Each experiment runs a virtual device in-process (``twr sim``'s firmware and physics, no
pacing), logs everything it streams to ``DIR/<experiment>.mcap`` exactly as ``twr log``
would, and measures its figures from that telemetry — the numbers a user with the real
robot and a logger would get:

* Chapter 4, Cases 1-3 (line, circle, lemniscate (4.50)-(4.58)): the twmr's tracking SMC
  (4.41) against the PID baseline (``twr sim twmr --controller pid``), both through the
  Due's wheel PIDs, from the initial postures of Section 4.5.1 (Figs 4.6-4.23);
* Section 5.5: the twip's SMC (5.41) through its firmware from x0 = [0.02, 0, 0.4363, 0]
  (Figs 5.6-5.11);
* Section 6.3: the Chapter 6 static output feedback SMC on the 5° slope from
  y0 = [0.2, 0.3142, 0] under matched and unmatched disturbances (Figs 6.3-6.5).

The report (``report.html``, self-contained; ``report.md``) puts every measured number
beside what the thesis states and says where they disagree; ``DIR/<figure>.csv`` holds
each figure's data, ``reproduce.json`` the numbers.
"""

from __future__ import annotations

from .report import reproduce

__all__ = ["reproduce"]
