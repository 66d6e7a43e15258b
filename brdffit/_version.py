"""The one place the version is written: pyproject.toml reads it (setuptools `dynamic`), `brdffit.__version__`
and `brdffit --version` show it, and every results.jsonl record carries it in its `settings`."""

__version__ = "0.1.0"
