"""`brdffit convert`: an NBRDF network or a fitted model to a MERL `.binary` (docs/export.md, "MERL").

    brdffit convert IN.h5 OUT.binary
    brdffit convert RESULTS.jsonl OUT.binary --material M --model NAME

The source is evaluated at every MERL bin centre (φh = 0; `brdffit.data.merl.model_to_merl`); bins with a
direction below the horizon are stored as MERL's invalid mark (-1). The file is written to a temporary name
and renamed, so nothing is half-written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from brdffit.errors import BrdffitError


class ConvertError(BrdffitError):
    """A conversion that cannot be done (one line)."""


class _Tabulated:
    """A callable f(wi, wo) seen as a parameterless model, for `model_to_merl`."""

    def __init__(self, fn):
        self._fn = fn

    def params_from(self, values):
        return {}

    def eval(self, params, wi, wo):
        return self._fn(wi, wo)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="NBRDF .h5, or results.jsonl (then --material and --model)")
    parser.add_argument("output", help="MERL .binary to write")
    parser.add_argument("--material", help="material of the results line to convert")
    parser.add_argument("--model", help="model of the results line to convert")


def _from_results(path: Path, material, model):
    from brdffit.export import ExportError, select
    from brdffit.models import get_model
    from brdffit.results import read_results

    if not material or not model:
        raise ConvertError(f"{path}: converting a results file needs --material and --model")
    try:
        records = read_results(path)
    except (OSError, ValueError) as e:
        raise ConvertError(f"{path}: cannot read results ({e})") from None
    try:
        (rec,) = select(records, (material,), (model,), str(path))
    except ExportError as e:
        raise ConvertError(str(e)) from None
    return get_model(rec["model"]), rec["params"], f"{material}_{model}"


def run(args) -> int:
    from brdffit.data.merl import model_to_merl, write_merl

    src, out = Path(args.input), Path(args.output)
    if out.suffix != ".binary":
        raise ConvertError(f"{out}: the output must be a MERL .binary file")
    if not src.is_file():
        raise ConvertError(f"{src}: no such file")
    if src.suffix == ".h5":
        from brdffit.data.nbrdf import nbrdf_eval, read_nbrdf

        weights = read_nbrdf(src)
        model, params, name = _Tabulated(lambda wi, wo: nbrdf_eval(weights, wi, wo)), {}, src.stem
    elif src.suffix == ".jsonl":
        model, params, name = _from_results(src, args.material, args.model)
    else:
        raise ConvertError(f"{src}: expected an NBRDF .h5 or a results .jsonl")
    if not out.parent.is_dir():
        raise ConvertError(f"{out.parent}: no such directory")
    write_merl(out, model_to_merl(model, params, name=name))
    from brdffit.export import _umask

    out.chmod(0o666 & ~_umask())  # write_merl's temporary file is private; the result is an ordinary file
    print(f"wrote {out} ({name}, MERL 90x90x180)")
    return 0
