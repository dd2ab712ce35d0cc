"""The motor-rig experiments: duty schedules (duty, hold s) driven by device time."""

from __future__ import annotations

THESIS_DUTIES = (0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80)


def schedule(name: str) -> list[tuple[float, float]]:
    """``thesis``: nine duties 5 %…80 % held until steady (3 s), then 0 -> duty steps with
    coasts between them, 8 times over six duties (48 stages, as the thesis's 45 runs; each
    step held 2 s also adds a steady point at a seventh of the speeds), and a reverse sweep
    so friction is seen in both directions.  ``quick``: about a minute."""
    if name == "thesis":
        s = [(0.0, 2.0)] + [(d, 3.0) for d in THESIS_DUTIES] + [(0.0, 2.0)]
        for _ in range(8):
            for d in (0.25, 0.35, 0.45, 0.55, 0.65, 0.75):
                s += [(d, 2.0), (0.0, 1.2)]
        s += [(-d, 2.0) for d in (0.2, 0.4, 0.6)] + [(0.0, 1.5)]
        return s
    if name == "quick":
        s = [(0.0, 2.0)] + [(d, 2.0) for d in (0.1, 0.25, 0.4, 0.55, 0.7)] + [(0.0, 2.0)]
        for _ in range(5):
            for d in (0.3, 0.6):
                s += [(d, 1.2), (0.0, 1.2)]
        s += [(-0.3, 1.5), (-0.6, 1.5), (0.0, 1.5)]
        return s
    raise ValueError(f"unknown protocol {name!r}; use thesis or quick")


def duration(name: str) -> float:
    return sum(h for _, h in schedule(name))
