"""MERL `.binary`: the fitted model tabulated at every bin centre (docs/formats.md; docs/export.md, "MERL").

Any model can be tabulated (`brdffit.data.merl.model_to_merl`); `evaluate` is the nearest-bin lookup a MERL
reader does (`brdffit.data.merl.lookup`). On the measurement set, whose directions are bin centres, the table
equals the model to float64 rounding (the file stores value / scale, ≤ 1 ulp off), so the export is exact
there; between bin centres a reader's nearest-bin (or interpolated) lookup is the renderer's business.
"""

from __future__ import annotations

from brdffit.data.merl import lookup, model_to_merl, write_merl
from brdffit.export.base import Exported
from brdffit.models import get_model

EXTENSION = "binary"


def express(model_name: str, params: dict) -> Exported:
    table = model_to_merl(get_model(model_name), params)
    return Exported({"table": table}, lambda wi, wo: lookup(table, wi, wo))


def write(path, exported: Exported, name: str) -> None:
    write_merl(path, exported.spec["table"])
