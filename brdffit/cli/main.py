"""The `brdffit` command line (DESIGN.md §8).

    brdffit fit DATA... --model NAME [--model NAME ...] --out results.jsonl [--resume] [--metric ngan|low-e2]
    brdffit report [DATA...] [--published DIR] [--model NAME ...] [--out DIR]
    brdffit plot fresnel|ndf|lobe|slice ... --out FILE.png
    brdffit render DATA --model NAME ... --out FILE.png
    brdffit models
    brdffit export RESULTS.jsonl [--material M] [--model NAME] --format mitsuba|mtlx|gltf|merl --out DIR
    brdffit convert IN.h5|RESULTS.jsonl OUT.binary [--material M --model NAME]

Errors a user can act on (bad file, unknown model, ...) print one line on stderr and exit 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from brdffit.errors import BrdffitError
from brdffit.precision import enable_x64

# verb -> module with add_arguments(parser) and run(args) -> int (imported only when the verb is used)
VERBS = {
    "fit": ("brdffit.cli.fit", "fit models to materials, one results.jsonl line per (material, model)"),
    "report": ("brdffit.cli.report", "Ngan-style error tables and figures"),
    "plot": ("brdffit.cli.plot", "Fresnel, NDF, lobe and slice plots"),
    "render": ("brdffit.cli.render", "render spheres of fitted models beside the measured reference"),
    "models": ("brdffit.cli.models", "list the models and their parameters"),
    "export": ("brdffit.cli.export", "write fits as Mitsuba 3, MaterialX, glTF 2.0 or MERL files (docs/export.md)"),
    "convert": ("brdffit.cli.convert", "an NBRDF .h5 or a fitted model to a MERL .binary"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's own convention), no usage dump
        self.exit(2, f"brdffit: error: {message} (see '{self.prog} --help')\n")


def build_parser(verb: str | None = None) -> argparse.ArgumentParser:
    """The parser; only the module of `verb` (the one being run) is imported, so `brdffit models` stays quick
    and one verb's heavy imports never slow another down."""
    parser = _Parser(prog="brdffit", description="Fit and compare analytic BRDF models against measured data.")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True
    for name, (module, help_text) in VERBS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == verb:
            try:
                mod = importlib.import_module(module)
            except ModuleNotFoundError as e:
                if e.name != module:
                    raise
                raise BrdffitError(f"'brdffit {name}' is not available in this build ({module} is missing)") from None
            mod.add_arguments(p)
            p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    verb = next((a for a in argv if not a.startswith("-")), None)
    enable_x64()  # fitting, metrics and reports run in float64 (brdffit.precision)
    try:
        args = build_parser(verb).parse_args(argv)
        return int(args._run(args) or 0)
    except BrdffitError as e:
        print(f"brdffit: error: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        print(f"brdffit: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("brdffit: interrupted (finished results are kept; rerun with --resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
