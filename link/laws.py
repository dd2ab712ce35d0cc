"""Which robot runs which control law with which ``set_gains`` fields: the one table the
catalog's two controller enums, the firmware's dispatch (``TWR_LAWS``) and the design tools
read."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Law:
    """One control law a robot runs: what ``set_mode``'s ``controller`` calls it (``law``),
    what ``set_gains``' ``controller`` calls its gains (``gains``; None: not settable)
    and the ``set_gains`` fields it reads."""

    law: str
    robot: str
    gains: str | None
    fields: tuple[str, ...]
    thesis: str


# The one table of which robot runs which law with which gains.  Its order fixes the two
# enums below (their labels' order is their wire encoding): never reorder, only append.
LAWS = (
    Law("smc", "twmr", "twmr_smc", ("k1", "k2", "rho", "delta"), "tracking SMC (4.41), Table 4.1"),
    Law("smc", "twip", "twip_smc", ("delta1", "delta2", "delta3", "rho"), "balancing SMC (5.41), Section 5.5"),
    Law("sofc", "twip", "twip_sofc", ("sofc_k1", "sofc_k2", "sofc_switching_gain", "sofc_boundary_layer"),
        "static output feedback SMC (6.49), Section 6.3"),
    Law("pid", "twmr", "pid", ("kp", "ki", "kd"), "the PID baseline of Section 4.5"),
)
# set_gains' controller: its labels in the order they were added (twip_sofc came last)
CONTROLLERS = ("twmr_smc", "twip_smc", "pid", "twip_sofc")
assert set(CONTROLLERS) == {w.gains for w in LAWS if w.gains}
CONTROL_LAWS = tuple(dict.fromkeys(w.law for w in LAWS))  # what set_mode's controller selects


def laws_of(robot: str) -> tuple[str, ...]:
    """The ``set_mode`` controller values ``robot`` runs (the first is its default)."""
    return tuple(w.law for w in LAWS if w.robot == robot)


def law_of_gains(gains: str) -> Law | None:
    """The law whose ``set_gains`` controller value is ``gains``."""
    return next((w for w in LAWS if w.gains == gains), None)
