"""The identification's own checks: the steady segments against what the protocol planned,
the fitted K_E against the datasheet's, the inertia cross-checks beyond any method's bias.
What disagrees beyond its stated uncertainty is listed (``methods["disagreements"]``) and
makes `twr identify` exit 1, the parameters written and flagged."""

from __future__ import annotations

from . import data
from .datasheet import Datasheet


def planned_segments(rec: data.Recording) -> int | None:
    """How many steady segments the recording's protocol (a log of `twr identify run`)
    plans within the time the recording covers; None when it names no protocol."""
    name = rec.source.get("protocol")
    if name not in ("thesis", "quick"):
        return None
    from .protocol import schedule

    n, t = 0, 0.0
    for duty, hold in schedule(name):
        if t + hold > rec.t[-1] + 0.5:
            break
        n += duty != 0 and hold >= data.STEADY_SKIP_S + data.MIN_STEADY_S
        t += hold
    return n


def steady_summary(rec: data.Recording, segs, dropped: dict, warnings: list) -> dict:
    """The steady segments found, left out and planned; a ``shortfall`` when fewer were
    found (or explained by breakaway) than the protocol planned."""
    planned = planned_segments(rec)
    out = {"found": len(segs), "dropped": dict(dropped), "planned": planned, "shortfall": None}
    if planned is not None and len(segs) + dropped["not_turning"] < planned:
        out["shortfall"] = (f"{len(segs)} steady segments of the {planned} the {rec.source['protocol']} "
                            f"protocol planned ({dropped['short']} too short, {dropped['unsettled']} unsettled): "
                            "its holds were cut short in device time (frames lost, or a device that ran ahead "
                            "of the link), so the friction fit rests on fewer points than it should")
        warnings.append(out["shortfall"])
    return out


# the datasheet's no-load speed, and so its K_E (C.9), holds to about this (a typical
# ±10-15 % speed tolerance, and the thesis's Table B.1 itself agrees with its own motor's
# fit within 1 %); beyond it the fitted speeds, not the motor, are off
DATASHEET_KE_TOLERANCE = 0.25
# a disagreement this many combined σ wide is no method's bias but a wrong input
GROSS_Z = 30.0
GROSS_CAUSE = ("a disagreement this large usually means a wrong encoder resolution (--cpr), a "
               "wrong gear ratio (the datasheet's gear_ratio) or a unit (current in mA, time in ms)")


def disagreements(rec, sheet: Datasheet, K_E: float, elec, methods: dict, warnings: list) -> list[str]:
    """The identification's own checks that disagree beyond their stated uncertainty: the
    fitted K_E against the datasheet's (C.9), and the inertia cross-checks beyond GROSS_Z.
    Each also stands in ``warnings``; a command that finds any exits 1."""
    out = []
    if methods["steady"]["shortfall"]:
        out.append(methods["steady"]["shortfall"])
    if elec is not None:
        ratio = K_E / sheet.K_E
        check = {"datasheet_K_E": sheet.K_E, "ratio": float(ratio),
                 "tolerance": DATASHEET_KE_TOLERANCE, "agrees": bool(abs(ratio - 1) <= DATASHEET_KE_TOLERANCE)}
        methods["electrical"]["datasheet_check"] = check
        if not check["agrees"]:
            cpr = 4 * int(round(rec.cpr / ratio / 4))  # a quadrature encoder's count is a multiple of 4
            line = (f"K_E: the steady-state fit gives {K_E:.4g} V·s/rad, {ratio:.3g}× the datasheet's "
                    f"{sheet.K_E:.4g} (C.9, from its no-load speed; they agree within "
                    f"{DATASHEET_KE_TOLERANCE:.0%} for a motor of that datasheet): the measured speeds are "
                    f"{1 / ratio:.3g}× off, which usually means a wrong encoder resolution (--cpr {rec.cpr} "
                    f"given; --cpr {cpr} would match), a wrong gear ratio, or the wrong datasheet")
            warnings.append(line)
            out.append(line)
    for name, summ in (methods.get("inertia") or {}).items():
        # 3-30 σ is a method's own bias (CAUSES; the stated σ holds the scatter, not every
        # bias: the Kalman check sits at 3.8 σ on a good run): a warning; beyond, a wrong input
        if isinstance(summ, dict) and summ.get("agrees") is False and summ["z"] > GROSS_Z:
            out.append(f"inertia: {name} is {summ['z']:.1f} combined σ from the chosen J_M")
    return out
