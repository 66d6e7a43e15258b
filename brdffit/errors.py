"""Errors a user can act on. The CLI prints `str(error)` as one line on stderr and exits 2 (docs/cli.md); any
other exception is an internal error (exit 1, traceback with --debug)."""


class BrdffitError(Exception):
    """Base class for every error brdffit reports to a user (no traceback from the CLI)."""


class DataError(BrdffitError):
    """Unreadable or invalid reflectance data; the message names the file and what was expected."""


class FitError(BrdffitError):
    """A fit that cannot be run (e.g. every bin of the data is invalid)."""


class ResultsError(BrdffitError):
    """A results.jsonl file that cannot be used as asked: a damaged line (the message names the file and the
    line), a file that cannot be written, or records made with other fit settings than a resumed run's."""
