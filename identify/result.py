"""An identification's result and its file, ``params.json``.

:class:`Identification` is what :func:`~twr.identify.analysis.identify` returns: the chosen
value of every parameter (output shaft, with its standard deviation, unit and method),
every method's estimate, the data-quality warnings, the feed-forward fit, and the
evidence the report draws (not written to the file).  ``to_json()`` is ``params.json``;
:meth:`Identification.load` reads it back, checks every field a design relies on and names
the first bad one.  The file is versioned (``"version": 2``); a file without a version is
read as version 1, whose layout is the same less the version and, in the earliest ones,
``methods.drive``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from twr.common.errors import UserError
from twr.common.files import read_json
from twr.common.reporting import json_default

PARAMS_VERSION = 2
PARAM_NAMES = ("K_T", "K_E", "B_M", "J_M", "T_i", "C_M")
PARAM_UNITS = {"K_T": "N·m/A", "K_E": "V·s/rad", "B_M": "N·m·s/rad", "J_M": "kg·m²",
               "T_i": "N·m", "C_M": "N·m·s²/rad²"}
# units a hand-edited or another tool's params.json may give, and their factor to the SI
# unit above (ASCII spellings too); any other unit is refused rather than read as SI
UNIT_FACTORS = {
    "K_T": {"N·m/A": 1.0, "Nm/A": 1.0, "N*m/A": 1.0, "mN·m/A": 1e-3, "mNm/A": 1e-3, "mN*m/A": 1e-3},
    "K_E": {"V·s/rad": 1.0, "Vs/rad": 1.0, "V*s/rad": 1.0, "mV·s/rad": 1e-3, "mV/(rad/s)": 1e-3,
            "V/(rad/s)": 1.0, "V/krpm": 60.0 / (2 * math.pi * 1000)},
    "B_M": {"N·m·s/rad": 1.0, "Nms/rad": 1.0, "N*m*s/rad": 1.0, "mN·m·s/rad": 1e-3, "mNms/rad": 1e-3},
    "J_M": {"kg·m²": 1.0, "kg*m^2": 1.0, "kgm2": 1.0, "kg·m^2": 1.0, "g·cm²": 1e-7, "g*cm^2": 1e-7,
            "gcm2": 1e-7, "kg·cm²": 1e-4, "kg*cm^2": 1e-4},
    "T_i": {"N·m": 1.0, "Nm": 1.0, "N*m": 1.0, "mN·m": 1e-3, "mNm": 1e-3, "mN*m": 1e-3},
    "C_M": {"N·m·s²/rad²": 1.0, "N*m*s^2/rad^2": 1.0},
}
SHAFTS = ("output", "motor")
SHAFTS_NOTE = ("every value refers to the output shaft; motor_side = output / gear ratio "
               "(K_T, K_E, T_i), / N² (B_M, J_M), / N³ (C_M)")


@dataclass(frozen=True)
class Identification:
    """``params``: name -> {value, std, unit, shaft, method, motor_side}; ``methods``: every
    method's estimate (friction fits, inertia methods, electrical, drive); ``evidence``:
    what the report draws (the steady points, the stages, the motor model)."""

    params: dict
    methods: dict
    warnings: list
    evidence: dict = field(default_factory=dict)
    feedforward: dict | None = None  # k_s, k_v, k_a (feedforward.py)

    @property
    def disagreements(self) -> list[str]:
        """The identification's own checks that disagree beyond their stated uncertainty
        (empty when all agree): a command exits 1 on any."""
        return list(self.methods.get("disagreements") or [])

    def value(self, name: str) -> float:
        """The chosen value of parameter ``name`` (output shaft)."""
        return float(self.params[name]["value"])

    @property
    def resistance_ohm(self) -> float | None:
        """The armature resistance the identification used (its slope fit or the datasheet)."""
        drive = self.methods.get("drive") or {}
        r = drive.get("R_ohm")
        return r if r is not None else (self.methods.get("electrical") or {}).get("R")

    @property
    def supply_v(self) -> float:
        return float((self.methods.get("drive") or {}).get("supply_v", 12.0))

    def feedforward_value(self, name: str) -> float | None:
        """k_s, k_v or k_a of the feed-forward fit, None when it was not fitted."""
        return ((self.feedforward or {}).get(name) or {}).get("value")

    def to_document(self) -> dict:
        """The ``params.json`` object."""
        methods = json.loads(json.dumps(self.methods, default=json_default))
        for v in methods.get("friction", {}).values():
            for k in ("omega", "torque", "residuals", "cov"):
                v.pop(k, None)
        ff = {k: v for k, v in (self.feedforward or {}).items() if k != "evidence"}
        return {"version": PARAMS_VERSION, **self.params, "feedforward": ff, "methods": methods,
                "warnings": self.warnings, "shafts": SHAFTS_NOTE}

    def to_json(self) -> str:
        return json.dumps(self.to_document(), indent=1, default=json_default)

    @staticmethod
    def load(path: Path) -> "Identification":
        """Read ``params.json``; a UserError names the file and the first bad field."""
        doc = read_json(path, "the params.json of `twr identify motor`",
                        "a params.json of `twr identify motor`")
        try:
            return Identification.from_document(doc)
        except ValueError as e:
            raise UserError(f"{path}: not a params.json of `twr identify motor` ({e})") from None

    @staticmethod
    def from_document(doc) -> "Identification":
        """The result a ``params.json`` object holds (version 1 or 2); ValueError names the
        first bad field."""
        if not isinstance(doc, dict):
            raise ValueError("the file holds no JSON object")
        version = doc.get("version", 1)
        if version not in (1, PARAMS_VERSION):
            raise ValueError(f"version {version!r}: written by another twr; this one reads 1 and "
                             f"{PARAMS_VERSION}")
        params = {}
        for name in PARAM_NAMES:
            p = doc.get(name)
            if not isinstance(p, dict):
                raise ValueError(f"{name} is missing")
            v = p.get("value")
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"{name}.value must be a finite number (got {json.dumps(v)[:40]})")
            if p.get("shaft", "output") not in SHAFTS:
                raise ValueError(f"{name}.shaft must be one of {', '.join(SHAFTS)} (got {p.get('shaft')!r})")
            unit = p.get("unit") or PARAM_UNITS[name]  # version 1 wrote none: SI
            factor = UNIT_FACTORS[name].get(unit)
            if factor is None:
                raise ValueError(f"{name}.unit {unit!r} is not one twr converts; give the value in "
                                 f"{PARAM_UNITS[name]} (or {', '.join(u for u in UNIT_FACTORS[name] if u != PARAM_UNITS[name])[:60]})")
            std = p.get("std")
            params[name] = {**p, "shaft": p.get("shaft", "output"), "unit": PARAM_UNITS[name],
                            "value": float(v) * factor,
                            "std": std * factor if isinstance(std, (int, float)) and not isinstance(std, bool) else std}
        methods = doc.get("methods", {})
        if not isinstance(methods, dict):
            raise ValueError("methods must be an object")
        ff = doc.get("feedforward") or {}
        if not isinstance(ff, dict):
            raise ValueError("feedforward must be an object")
        for k, v in ff.items():
            if isinstance(v, dict) and "value" in v and v["value"] is not None \
                    and not isinstance(v["value"], (int, float)):
                raise ValueError(f"feedforward.{k}.value must be a number")
        return Identification(params, methods, list(doc.get("warnings", [])), {}, ff or None)
