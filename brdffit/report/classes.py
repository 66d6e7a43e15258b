"""Material classes of the report's per-class tables and figures: the synthetic bank's own, else the MERL class
table shipped in the package."""

from __future__ import annotations

import csv
import functools
import importlib.resources
from pathlib import Path

from brdffit.errors import BrdffitError

CLASSES = ("diffuse", "plastic", "metal", "fabric", "paint", "other")
FIGURE_CLASSES = ("diffuse", "plastic", "metal", "fabric", "paint")


@functools.cache
def merl_classes(path: str | None = None) -> dict[str, str]:
    """MERL material name -> class (diffuse | plastic | metal | fabric | paint | other): the table shipped in the
    package (`brdffit/data/merl_classes.csv`, read through importlib.resources so an installed wheel has it),
    or the CSV at `path`."""
    p = Path(path) if path else importlib.resources.files("brdffit.data") / "merl_classes.csv"
    if not p.is_file():
        raise BrdffitError(f"{p}: no such material-class table (expected a CSV with columns material,class)")
    with p.open(newline="", encoding="utf-8") as fh:
        return {row["material"]: row["class"] for row in csv.DictReader(fh)}


def material_class(material) -> str:
    """Class of a `brdffit.data.sources.Material`: the synthetic bank's own, else the MERL class table."""
    if material.kind == "synthetic":
        from brdffit.data import synthetic

        try:
            return synthetic.material_class(material.name)
        except KeyError:
            return "other"
    return merl_classes().get(material.name, "other")
