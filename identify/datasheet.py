"""Motor datasheet constants (thesis Table B.1, eqs. C.8 and C.9) and their consistency.

Fields (TOML or JSON; speeds and torques at the output shaft): ``voltage_v``,
``no_load_speed_rpm``, ``no_load_current_a``, ``stall_current_a``, ``stall_torque_nm``,
``resistance_ohm``, ``inductance_h``, ``gear_ratio``; optional ``torque_constant_nm_per_a``
and ``back_emf_v_s_per_rad`` override the derived constants.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from twr.common.errors import UserError
from twr.models.constants import TABLE_B1

REQUIRED = ("voltage_v", "no_load_speed_rpm", "no_load_current_a", "stall_current_a",
            "stall_torque_nm", "resistance_ohm", "inductance_h", "gear_ratio")


@dataclass(frozen=True)
class Datasheet:
    voltage_v: float = TABLE_B1.voltage_v
    no_load_speed_rpm: float = TABLE_B1.no_load_speed_rpm
    no_load_current_a: float = TABLE_B1.no_load_current_a
    stall_current_a: float = TABLE_B1.stall_current_a
    stall_torque_nm: float = TABLE_B1.stall_torque_nm
    resistance_ohm: float = TABLE_B1.resistance_ohm
    inductance_h: float = TABLE_B1.inductance_h
    gear_ratio: float = TABLE_B1.gear_ratio
    torque_constant_nm_per_a: float | None = None
    back_emf_v_s_per_rad: float | None = None
    source: str = "thesis Table B.1"

    @property
    def K_T(self) -> float:
        """(C.8): K_T = T_stall / (I_stall − I_no-load) [N·m/A], output shaft."""
        if self.torque_constant_nm_per_a is not None:
            return self.torque_constant_nm_per_a
        return self.stall_torque_nm / (self.stall_current_a - self.no_load_current_a)

    @property
    def K_E(self) -> float:
        """(C.9): K_E = (V_max − I_no-load·R) / ω_no-load [V·s/rad], output shaft."""
        if self.back_emf_v_s_per_rad is not None:
            return self.back_emf_v_s_per_rad
        w = self.no_load_speed_rpm * 2 * math.pi / 60
        return (self.voltage_v - self.no_load_current_a * self.resistance_ohm) / w

    def warnings(self) -> list[str]:
        """What the figures cannot all be at once."""
        out = []
        ratio = self.K_T / self.K_E
        if abs(ratio - 1) > 0.1:
            out.append(f"datasheet: K_T/K_E = {ratio:.2f}, where an ideal motor has 1 in SI units; the "
                       "gap is gearbox loss and extrapolated stall figures, so torques from K_T·i "
                       "carry that uncertainty")
        i_max = self.voltage_v / self.resistance_ohm
        if self.stall_current_a > 1.05 * i_max:
            out.append(f"datasheet: a stall current of {self.stall_current_a:g} A exceeds what "
                       f"{self.voltage_v:g} V / {self.resistance_ohm:g} Ω allows ({i_max:.2f} A)")
        return out

    def table(self) -> dict:
        """Output- and motor-side constants, with their shafts."""
        n = self.gear_ratio
        return {"K_T": {"output": self.K_T, "motor": self.K_T / n, "unit": "N·m/A"},
                "K_E": {"output": self.K_E, "motor": self.K_E / n, "unit": "V·s/rad"},
                "R": {"value": self.resistance_ohm, "unit": "Ω"},
                "L": {"value": self.inductance_h, "unit": "H"}}

    def to_dict(self) -> dict:
        return asdict(self)


def load(path: Path | None) -> Datasheet:
    if path is None:
        return Datasheet()
    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such datasheet file")
    text = path.read_text()
    try:
        if path.suffix.lower() == ".toml":
            try:
                import tomllib
            except ModuleNotFoundError:  # Python 3.10: the same parser as a package
                import tomli as tomllib

            doc = tomllib.loads(text)
        else:
            doc = json.loads(text)
    except Exception as e:  # tomllib.TOMLDecodeError or json.JSONDecodeError
        raise UserError(f"{path}: not valid {'TOML' if path.suffix == '.toml' else 'JSON'} ({e})") from None
    doc = doc.get("motor", doc) if isinstance(doc, dict) else doc
    if not isinstance(doc, dict):
        raise UserError(f"{path}: expected a table of motor fields")
    missing = [k for k in REQUIRED if k not in doc]
    if missing:
        raise UserError(f"{path}: missing {', '.join(missing)} (fields of Table B.1, output shaft)")
    unknown = set(doc) - set(Datasheet.__dataclass_fields__)
    if unknown:
        raise UserError(f"{path}: unknown field(s) {', '.join(sorted(unknown))}")
    try:
        values = {k: (None if doc[k] is None else float(doc[k])) for k in doc if k != "source"}
    except (TypeError, ValueError):
        raise UserError(f"{path}: every field must be a number") from None
    if any(values[k] is None or values[k] <= 0 for k in REQUIRED):
        raise UserError(f"{path}: every field of Table B.1 must be a positive number")
    return Datasheet(**values, source=str(path))
