"""A design's result and its file, ``design.json``.

:class:`Design` carries the numbers a design report shows (``document``, read like a
mapping: ``d["gains"]``, ``d["model"]["k_v"]``) and its evidence, the simulated responses
(``traces``, drawn in the report and not written).  ``to_json()`` is ``design.json``, with
its ``version`` and ``kind``; :meth:`Design.load` reads it back, checking the gains against
the catalog's laws.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from twr.common.errors import UserError
from twr.common.files import read_json
from twr.common.reporting import json_default

DESIGN_VERSION = 1


def gains_fields(controller: str, **values: float) -> dict:
    """``set_gains``' fields (``gains.json``) for ``controller``: ``values``, every other field 0."""
    from twr.link.catalog import CATALOG

    names = CATALOG["set_gains"].field_names[1:]
    unknown = set(values) - set(names)
    if unknown:
        raise ValueError(f"set_gains has no field {', '.join(sorted(unknown))}")
    return {"controller": controller, **{k: float(values.get(k, 0.0)) for k in names}}
KINDS = ("twip", "wheel-pid", "sofc", "twmr")


@dataclass(frozen=True)
class Design(Mapping):
    kind: str          # "twip" or "wheel-pid"
    document: dict     # design.json's numbers
    traces: dict = field(default_factory=dict)  # the simulated responses (evidence)

    def __getitem__(self, key):
        return self.document[key]

    def __iter__(self):
        return iter(self.document)

    def __len__(self) -> int:
        return len(self.document)

    @property
    def gains(self) -> dict:
        """The ``set_gains`` fields (``gains.json``)."""
        return self.document["gains"]

    @property
    def warnings(self) -> list[str]:
        return list(self.document.get("warnings", []))

    @property
    def failure(self) -> str | None:
        """Why the design's own simulation failed (no gains are to be written), or None."""
        return self.document.get("failure")

    def to_json(self) -> str:
        return json.dumps({"version": DESIGN_VERSION, "kind": self.kind, **self.document}, indent=1,
                          default=json_default)

    @staticmethod
    def load(path: Path) -> "Design":
        """Read ``design.json``; a UserError names the file and the first bad field."""
        from twr.link.laws import law_of_gains

        doc = read_json(path, "the design.json of `twr design`", "a design.json of `twr design`")
        if not isinstance(doc, dict):
            raise UserError(f"{path}: not a design.json of `twr design` (no JSON object)")
        if doc.get("version", DESIGN_VERSION) != DESIGN_VERSION:
            raise UserError(f"{path}: version {doc.get('version')!r}: written by another twr")
        kind = doc.pop("kind", None)
        doc.pop("version", None)
        if kind not in KINDS:
            raise UserError(f"{path}: kind must be one of {', '.join(KINDS)} (got {kind!r})")
        gains = doc.get("gains")
        if not isinstance(gains, dict):
            raise UserError(f"{path}: gains is missing")
        if law_of_gains(gains.get("controller")) is None:
            raise UserError(f"{path}: gains.controller {gains.get('controller')!r} is no law of the catalog")
        return Design(kind, doc)
