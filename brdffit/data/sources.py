"""`load_materials`: the `Material`s (`brdffit.data.material`) of DATA arguments, whatever their source.

A DATA spec (docs/cli.md) is a MERL `.binary` (Matusik et al. 2003), an NBRDF `.h5` (Sztrajman et al. 2021),
a directory (every `.binary` and `.h5` directly in it, sorted by name), or `synthetic:NAME` / `synthetic:all`
(the synthetic bank, `brdffit.data.synthetic`).
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from brdffit.data import synthetic
from brdffit.data.material import Material
from brdffit.data.merl import merl_material
from brdffit.data.nbrdf import nbrdf_material
from brdffit.errors import DataError

KINDS = ("merl", "nbrdf", "synthetic")
SUFFIXES = {".binary": "merl", ".h5": "nbrdf"}
ACCEPTED = "a MERL .binary file, an NBRDF .h5 file, a directory of those, or synthetic:NAME / synthetic:all"


def _from_file(path: Path, spec) -> Material:
    kind = SUFFIXES.get(path.suffix.lower())
    if kind == "merl":
        return merl_material(path)
    if kind == "nbrdf":
        return nbrdf_material(path)
    raise DataError(f"{spec}: unsupported file type {path.suffix or '(no suffix)'!r}; expected {ACCEPTED}")


def _synthetic(spec: str) -> list[Material]:
    name = spec.split(":", 1)[1].strip()
    if not name:
        raise DataError(f"{spec!r}: empty synthetic name; expected synthetic:NAME or synthetic:all")
    return list(synthetic.load(name))


def _expand(spec) -> list[Material]:
    if isinstance(spec, str) and spec.startswith("synthetic:"):
        return _synthetic(spec)
    if not isinstance(spec, str | PathLike):
        raise DataError(f"{spec!r}: not a data spec; expected {ACCEPTED}")
    path = Path(spec)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in SUFFIXES)
        if not files:
            raise DataError(f"{spec}: directory holds no .binary or .h5 files; expected {ACCEPTED}")
        return [_from_file(p, p) for p in files]
    if path.is_file():
        return [_from_file(path, spec)]
    raise DataError(f"{spec}: no such file or directory; expected {ACCEPTED}")


def load_materials(specs: str | PathLike | Sequence[str | PathLike]) -> list[Material]:
    """Materials of one spec or a list of specs, in order (directories expand sorted by file name); a source
    named twice is kept once. Raises `DataError` naming a spec it cannot use and listing what is accepted."""
    if isinstance(specs, str | PathLike):
        specs = [specs]
    out: list[Material] = []
    seen: set[str] = set()
    for spec in specs:
        for m in _expand(spec):
            key = m.source if m.kind == "synthetic" else str(Path(m.source).resolve())
            if key not in seen:
                seen.add(key)
                out.append(m)
    if not out:
        raise DataError(f"no materials given; expected {ACCEPTED}")
    return out
