"""The `brdffit` command line (docs/cli.md).

    brdffit fit DATA... --model NAME [--model NAME ...] --out results.jsonl [--resume | --overwrite]
    brdffit report [DATA...] [--published DIR] [--model NAME ...] [--out DIR]
    brdffit plot fresnel|ndf|lobe|slice ... --out FILE.png
    brdffit render DATA --model NAME ... --out FILE.png
    brdffit models [--json]
    brdffit export RESULTS.jsonl [--material M] [--model NAME] --format mitsuba|mtlx|gltf|merl --out DIR
    brdffit convert IN.h5|RESULTS.jsonl OUT.binary [--material M --model NAME]
    brdffit --version

Exit status: 0 done; 2 a user error (bad file, unknown model, damaged results line, ...: one line on stderr,
nothing fitted); 3 done, but some inputs were skipped (each named on stderr); 1 an internal error (a bug:
one line, and the traceback with `--debug` or BRDFFIT_DEBUG=1); 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback

from brdffit import compile_cache
from brdffit._version import __version__
from brdffit.errors import BrdffitError
from brdffit.precision import enable_x64

EXIT_OK, EXIT_INTERNAL, EXIT_USER, EXIT_SKIPPED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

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

EPILOG = (
    "exit status: 0 done; 2 user error (nothing done); 3 done, some inputs skipped (named on stderr); "
    "1 internal error (rerun with --debug or BRDFFIT_DEBUG=1 for the traceback); 130 interrupted. "
    "Reference: docs/cli.md."
)


class HelpFormatter(argparse.HelpFormatter):
    """Shows every option's default: '(default: X)' is added to a help text that does not already state one,
    for options whose default says something (not None, False or an empty list)."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if (
            "%(default)" in text
            or "default" in text
            or default is None
            or default is False
            or default is argparse.SUPPRESS
            or (isinstance(default, list | tuple) and not default)
            or not action.option_strings
        ):
            return text
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else default
        return f"{text} (default: {shown})".replace("%", "%%") if text else f"(default: {shown})"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)  # every parser and subparser shows its defaults
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, exit 2 (argparse's own convention), no usage dump
        self.exit(EXIT_USER, f"brdffit: error: {message} (see '{self.prog} --help')\n")


def build_parser(verb: str | None = None) -> argparse.ArgumentParser:
    """The parser; only the module of `verb` (the one being run) is imported, so `brdffit models` stays quick
    and one verb's heavy imports never slow another down."""
    parser = _Parser(
        prog="brdffit", description="Fit and compare analytic BRDF models against measured data.", epilog=EPILOG
    )
    parser.add_argument("--version", action="version", version=f"brdffit {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="print the traceback of an error (also: environment BRDFFIT_DEBUG=1); may be given after the verb",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True
    for name, (module, help_text) in VERBS.items():
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=EPILOG)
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


def _debug_requested(argv: list[str]) -> tuple[bool, list[str]]:
    """--debug anywhere on the line (before or after the verb), or BRDFFIT_DEBUG set to a true value."""
    env = os.environ.get("BRDFFIT_DEBUG", "").strip().lower() not in ("", "0", "false", "no", "off")
    rest = [a for a in argv if a != "--debug"]
    return env or len(rest) != len(argv), rest


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug, argv = _debug_requested(argv)
    verb = next((a for a in argv if not a.startswith("-")), None)
    enable_x64()  # fitting, metrics and reports run in float64 (brdffit.precision)
    compile_cache.enable()  # compiled programs are kept on disk: a second run skips compilation
    try:
        args = build_parser(verb).parse_args(argv)
        return int(args._run(args) or 0)
    except BrdffitError as e:  # a user error: the message names the file / value and what was expected
        if debug:
            traceback.print_exc()
        print(f"brdffit: error: {e}", file=sys.stderr)
        return EXIT_USER
    except OSError as e:
        if isinstance(e, BrokenPipeError):
            return _broken_pipe()
        if e.filename is None:
            return _internal(e, debug)
        # a file the system refused (permissions, a missing folder, a full disk): the user can act on it
        if debug:
            traceback.print_exc()
        print(f"brdffit: error: {e.filename}: {e.strerror or e}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        print("brdffit: interrupted (finished results are kept; rerun with --resume)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:  # anything else is a bug in brdffit (or a library): say so, keep the traceback
        return _internal(e, debug)


def _internal(e: BaseException, debug: bool) -> int:
    if debug:
        traceback.print_exc()
        print(f"brdffit: internal error: {type(e).__name__}: {e}", file=sys.stderr)
    else:
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        print(
            f"brdffit: internal error: {type(e).__name__}{': ' + first if first else ''} "
            "(rerun with --debug for the traceback)",
            file=sys.stderr,
        )
    return EXIT_INTERNAL


def _broken_pipe() -> int:
    """`brdffit models | head`: the reader left; not an error of ours (stdout is pointed at /dev/null so that
    Python's own flush at exit stays quiet)."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
