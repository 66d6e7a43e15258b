"""results.jsonl: one JSON object per (material, model) fit, appended as fits finish (docs/formats.md).

Appends are flushed and fsync'd line by line, so an interrupted run keeps every finished fit. A run killed in
the middle of writing can leave a partial last line; `read_results` ignores it and `repair` cuts it off
before a resumed run appends to the file. Any other line that is not a JSON object with "material" and
"model" is damaged: reading stops with a `ResultsError` naming the file and the line, unless the caller asks
to skip damaged lines (then each is reported, never dropped silently; `set_aside` moves them to a side file).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from brdffit.errors import ResultsError

REQUIRED_KEYS = ("material", "model", "params", "error", "seconds", "iterations", "converged", "source")
IDENTITY_KEYS = ("material", "model")  # a line without these cannot be matched to a fit: damaged


def _clean(x):
    """JSON has no NaN/inf: write them as null (the reader maps null back to NaN)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


def append_result(path, record: dict) -> None:
    """Append one record as a line, flushed to disk before returning."""
    line = json.dumps(_clean(record), sort_keys=False)
    try:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(line + "\n")
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as e:
        raise ResultsError(f"{path}: cannot write results ({e.strerror or e})") from None


def repair(path) -> int:
    """Cut a partial (unterminated) last line left by an interrupted write; returns the bytes removed."""
    p = Path(path)
    if not p.exists():
        return 0
    data = p.read_bytes()
    if not data or data.endswith(b"\n"):
        return 0
    keep = data.rfind(b"\n") + 1
    with open(p, "r+b") as fh:
        fh.truncate(keep)
    return len(data) - keep


def _parse(raw: bytes) -> tuple[dict | None, str]:
    """(record, "") for a good line, (None, why) for a damaged one."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None, "not UTF-8 text"
    try:
        rec = json.loads(text)
    except json.JSONDecodeError as e:
        msg = e.msg[0].lower() + e.msg[1:].removesuffix(" at")
        return None, f"not JSON: {msg} at column {e.colno}"
    if not isinstance(rec, dict):
        return None, f"a JSON {type(rec).__name__}, not an object"
    missing = [k for k in IDENTITY_KEYS if k not in rec]
    if missing:
        return None, f"no {' or '.join(repr(k) for k in missing)} key"
    return rec, ""


def scan(path) -> tuple[list[dict], list[tuple[int, str]]]:
    """(records, damaged) of a results file: every complete good line in order, and (line number, why) of
    every damaged one. A partial last line (no newline: an interrupted write) is neither."""
    p = Path(path)
    try:
        data = p.read_bytes() if p.exists() else b""
    except OSError as e:
        raise ResultsError(f"{path}: cannot read results ({e.strerror or e})") from None
    lines = data.split(b"\n")
    complete = lines[:-1]  # the piece after the last newline is empty or a partial line
    records, damaged = [], []
    for number, raw in enumerate(complete, start=1):
        if not raw.strip():
            continue
        rec, why = _parse(raw)
        if rec is None:
            damaged.append((number, why))
        else:
            records.append(rec)
    return records, damaged


def describe_damaged(path, damaged: list[tuple[int, str]]) -> str:
    """One line naming the file and the damaged line numbers (the first reason spelled out)."""
    if len(damaged) == 1:
        return f"{path}: damaged results line {damaged[0][0]} ({damaged[0][1]})"
    numbers = ", ".join(str(n) for n, _ in damaged[:10]) + (", ..." if len(damaged) > 10 else "")
    return f"{path}: damaged results lines {numbers} (line {damaged[0][0]}: {damaged[0][1]})"


def read_results(path, skip_damaged: bool = False, warn: Callable[[str], None] | None = None) -> list[dict]:
    """All complete records of a results file, in order (a partial last line is skipped).

    A damaged line raises `ResultsError` naming the file and the line; with `skip_damaged` the damaged lines
    are left out and reported through `warn` (one line) instead."""
    records, damaged = scan(path)
    if damaged:
        if not skip_damaged:
            raise ResultsError(describe_damaged(path, damaged) + "; fix or remove it")
        if warn is not None:
            warn("skipping " + describe_damaged(path, damaged))
    return records


def set_aside(path, damaged: list[tuple[int, str]]) -> Path:
    """Move the damaged lines of `path` (numbers from `scan`) to `<path>.damaged` (appended, each line kept as
    it was) and rewrite `path` without them (atomically: a temporary file replaces it). Returns the side file."""
    p = Path(path)
    side = p.with_name(p.name + ".damaged")
    bad = {n for n, _ in damaged}
    lines = p.read_bytes().split(b"\n")
    keep = [raw for i, raw in enumerate(lines, start=1) if i not in bad]
    moved = [lines[i - 1] for i in sorted(bad)]
    try:
        with open(side, "ab") as fh:
            fh.write(b"".join(raw + b"\n" for raw in moved))
            fh.flush()
            os.fsync(fh.fileno())
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=p.name + ".", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(b"\n".join(keep))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as e:
        raise ResultsError(f"{path}: cannot set damaged lines aside ({e.strerror or e})") from None
    return side


def done_pairs(path) -> set[tuple[str, str]]:
    """(material, model) pairs already in a results file."""
    return {(r["material"], r["model"]) for r in read_results(path)}
