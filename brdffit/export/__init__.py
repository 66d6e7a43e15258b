"""Export fits to renderers: Mitsuba 3 XML, MaterialX, glTF 2.0, MERL .binary (docs/export.md).

`export_results(records, fmt, out, materials, models)` writes `{material}_{model}.{ext}` (':' in a model name
written as '-') per selected results.jsonl record, plus `out/export.json`: one entry per file with
`file, material, model, format, exact, max_rel_dev` (and `notes` on what is approximated), where
max_rel_dev = max over the standard measurement set's directions (the 4-D standard set,
`brdffit.measure_aniso`, for an anisotropic model) of max_c |f_target,c − f_ours,c| / max_c f_ours,c and
exact = max_rel_dev ≤ 1e-3. Every (material, model) is checked and expressed before anything is written; the
files are written into a temporary folder beside `out` and moved in at the end, so a failure leaves
`out` as it was.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from brdffit.export.base import EXACT_TOLERANCE, CannotExpress, Exported, ExportError, max_rel_dev

FORMATS = ("mitsuba", "mtlx", "gltf", "merl")


def _float64() -> None:
    """Deviations and MERL tables are float64 (docs/export.md): switch JAX to float64 where `import brdffit`
    does not already (brdffit.precision, where this build has it)."""
    try:
        from brdffit.precision import enable_x64
    except ImportError:  # this build enables float64 on import
        return
    enable_x64()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def format_module(fmt: str):
    """The module of a format name; ExportError for an unknown one."""
    if fmt not in FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; valid formats: {', '.join(FORMATS)}")
    return importlib.import_module(f"brdffit.export.{fmt}")


def file_name(material: str, model: str, ext: str) -> str:
    """`{material}_{model}.{ext}` with ':' (and path separators) in either written as '-'."""

    def clean(s):
        return "".join("-" if c in ":/\\" else c for c in s)

    return f"{clean(material)}_{clean(model)}.{ext}"


def select(records: list[dict], materials=(), models=(), source: str = "results") -> list[dict]:
    """The latest record per (material, model) matching the filters (all when a filter is empty), in file
    order of first appearance; ExportError when nothing matches or a named material/model has no record."""
    latest: dict[tuple[str, str], dict] = {}
    for rec in records:
        if not isinstance(rec, dict) or "material" not in rec or "model" not in rec or "params" not in rec:
            raise ExportError(f"{source}: a line is not a results record (needs material, model, params)")
        if materials and rec["material"] not in materials:
            continue
        if models and rec["model"] not in models:
            continue
        latest[(rec["material"], rec["model"])] = rec
    if not latest:
        want = f"material {' | '.join(materials) or '*'} and model {' | '.join(models) or '*'}"
        raise ExportError(f"{source}: no fit for {want}")
    for name, key in ((materials, 0), (models, 1)):
        missing = [n for n in name if n not in {k[key] for k in latest}]
        if missing:
            kind = "material" if key == 0 else "model"
            raise ExportError(f"{source}: no fit for {kind} {', '.join(map(repr, missing))} (with the other filters)")
    return list(latest.values())


def express(fmt: str, record: dict) -> Exported:
    from brdffit.models import UnknownModelError, get_model

    try:
        model = get_model(record["model"])
    except UnknownModelError as e:
        raise ExportError(f"material {record['material']!r}: {e}") from None
    mod = format_module(fmt)
    try:
        model.params_from(record["params"])
        return mod.express(model.name, record["params"])
    except CannotExpress as e:
        raise CannotExpress(f"material {record['material']!r}: {e}") from None
    except (KeyError, TypeError, ValueError) as e:
        raise ExportError(f"material {record['material']!r}, model {record['model']!r}: bad params ({e})") from None


def export_results(records: list[dict], fmt: str, out, materials=(), models=(), source="results", mset=None):
    """Write the export (see the module docstring); returns the export.json entries."""
    from brdffit.measure import measurement_set
    from brdffit.measure_aniso import anisotropic_set
    from brdffit.models import get_model

    _float64()
    mod = format_module(fmt)
    chosen = select(records, tuple(materials), tuple(models), source)
    exported = [(rec, express(fmt, rec)) for rec in chosen]  # everything checked before anything is written
    def set_for(model):  # the standard set of the model's kind (both builders are cached)
        if mset is not None:
            return mset
        return anisotropic_set("standard") if model.anisotropic else measurement_set()

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out}: exists and is not a directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        entries = []
        for rec, ex in exported:
            name = file_name(rec["material"], rec["model"], mod.EXTENSION)
            mod.write(tmp / name, ex, Path(name).stem)
            model = get_model(rec["model"])
            dev = max_rel_dev(ex.evaluate, model, rec["params"], set_for(model))
            entry = {
                "file": name,
                "material": rec["material"],
                "model": rec["model"],
                "format": fmt,
                "exact": bool(dev <= EXACT_TOLERANCE),
                "max_rel_dev": dev if dev != float("inf") else None,
            }
            if ex.notes:
                entry["notes"] = list(ex.notes)
            entries.append(entry)
        (tmp / "export.json").write_text(json.dumps(entries, indent=1) + "\n", encoding="utf-8")
        umask = _umask()
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's folder (and mkstemp's files) are private; the export is not
        for f in tmp.iterdir():
            os.chmod(f, 0o666 & ~umask)
        if not out.exists():
            os.replace(tmp, out)
        else:
            for e in entries:
                os.replace(tmp / e["file"], out / e["file"])
            os.replace(tmp / "export.json", out / "export.json")
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return entries


__all__ = ["FORMATS", "ExportError", "CannotExpress", "Exported", "export_results", "select", "file_name", "express"]
