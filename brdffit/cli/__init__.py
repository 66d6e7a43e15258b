"""The `brdffit` command line: `main` dispatches to one module per verb (`brdffit.cli.<verb>`)."""

from brdffit.cli.main import VERBS, build_parser, main  # noqa: F401
