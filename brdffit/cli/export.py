"""`brdffit export`: fitted results to renderer files (docs/export.md).

    brdffit export RESULTS.jsonl [--material M ...] [--model NAME ...] --format mitsuba|mtlx|gltf|merl --out DIR

Writes `{material}_{model}.{xml|mtlx|gltf|binary}` per matching fit and DIR/export.json (file, material, model,
format, exact, max_rel_dev). Nothing is written when any selected fit cannot be exported (one line, exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from brdffit.export import FORMATS, ExportError, export_results


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", help="results.jsonl (from brdffit fit)")
    parser.add_argument("--material", action="append", default=[], help="export this material only (repeatable)")
    parser.add_argument("--model", action="append", default=[], help="export this model only (repeatable)")
    parser.add_argument("--format", required=True, help=f"one of {', '.join(FORMATS)}")
    parser.add_argument("--out", required=True, help="output directory (created; existing files are replaced)")


def run(args) -> int:
    from brdffit.export import format_module
    from brdffit.results import read_results

    format_module(args.format)  # unknown format: one line before reading anything
    path = Path(args.results)
    if not path.is_file():
        raise ExportError(f"{path}: no such results file")
    try:
        records = read_results(path)
    except (OSError, ValueError) as e:
        raise ExportError(f"{path}: cannot read results ({e})") from None
    entries = export_results(records, args.format, args.out, args.material, args.model, source=str(path))
    for e in entries:
        dev = "inf" if e["max_rel_dev"] is None else f"{e['max_rel_dev']:.3g}"
        print(f"{e['file']}: {'exact' if e['exact'] else 'approximate'} (max_rel_dev {dev})")
    print(f"wrote {len(entries)} file(s) and export.json to {args.out}")
    return 0
