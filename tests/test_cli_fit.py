"""`brdffit fit` end to end: JSONL contract, kill + --resume loses and duplicates nothing, clear errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from brdffit.results import append_result, read_results, repair

SPECS = ["synthetic:chalk", "synthetic:gold", "synthetic:two-lobe-plastic"]
MODELS = ["lambert", "ward"]
KEYS = {"material", "model", "params", "error", "seconds", "iterations", "converged", "source"}


def _cli(*args, **kw):
    return [sys.executable, "-m", "brdffit.cli", *args]


def _fit_args(out, *extra):
    args = ["fit", *SPECS, "--out", str(out), "--quick"]
    for m in MODELS:
        args += ["--model", m]
    return _cli(*args, *extra)


def test_kill_and_resume_loses_and_duplicates_nothing(tmp_path):
    out = tmp_path / "results.jsonl"
    # the compilation cache on, as users run it: the resumed run loads the programs the killed one compiled
    env = {**os.environ, "BRDFFIT_COMPILE_CACHE": str(tmp_path / "xla")}
    proc = subprocess.Popen(_fit_args(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 600
    while time.time() < deadline:
        if out.exists() and len(read_results(out)) >= 2:
            break
        if proc.poll() is not None:
            pytest.fail(f"fit exited before it could be interrupted: {proc.stderr.read()}")
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    first = read_results(out)
    assert 2 <= len(first) < len(SPECS) * len(MODELS)
    # a kill in the middle of a write leaves a partial line: simulate it on top
    with open(out, "a") as fh:
        fh.write('{"material": "synthetic-partial", "mod')
    done = subprocess.run(_fit_args(out, "--resume"), capture_output=True, text=True, timeout=900, env=env)
    assert done.returncode == 0, done.stderr
    assert "resuming" in done.stderr
    records = read_results(out)
    pairs = [(r["material"], r["model"]) for r in records]
    assert len(pairs) == len(set(pairs)) == len(SPECS) * len(MODELS)
    assert records[: len(first)] == first  # what was written before the kill is kept as it was
    for r in records:
        assert KEYS <= set(r)
        assert r["error"] >= 0 and r["converged"] in (True, False)
        assert set(r["params"]) >= {"kd"}
    # every line parses on its own (no partial line left behind)
    for line in out.read_text().splitlines():
        json.loads(line)
    assert "median error" in done.stdout  # the summary table


def test_repair_cuts_only_a_partial_last_line(tmp_path):
    p = tmp_path / "r.jsonl"
    append_result(p, {"material": "a", "model": "m", "error": float("nan")})
    p.write_text(p.read_text() + '{"material": "b"')
    assert len(read_results(p)) == 1
    assert read_results(p)[0]["error"] is None  # NaN is written as null (JSON has no NaN)
    assert repair(p) > 0 and p.read_text().endswith("\n") and repair(p) == 0


@pytest.mark.parametrize(
    "args, expect",
    [
        (["fit", "synthetic:chalk", "--model", "nope", "--out", "X"], "valid models: "),
        (["fit", "/no/such/file.h5", "--model", "ward", "--out", "X"], "no such file"),
        (["fit", "synthetic:nope", "--model", "ward", "--out", "X"], "unknown synthetic target"),
        (["fit", "synthetic:chalk", "--out", "X"], "--model"),
    ],
)
def test_bad_input_is_one_clear_line(tmp_path, args, expect):
    args = [a.replace("X", str(tmp_path / "r.jsonl")) for a in args]
    res = subprocess.run(_cli(*args), capture_output=True, text=True, timeout=300)
    assert res.returncode == 2
    assert expect in res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_all_invalid_material_is_an_error(tmp_path):
    import numpy as np

    from brdffit.data.merl import MerlTable, write_merl

    path = tmp_path / "dead.binary"
    write_merl(path, MerlTable.from_values(np.full((3, 90, 90, 180), -1.0)))
    res = subprocess.run(_cli("fit", str(path), "--model", "ward", "--out", str(tmp_path / "r.jsonl")),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "every bin" in res.stderr and "Traceback" not in res.stderr


def test_models_lists_every_model_with_params():
    from brdffit.models import REGISTRY

    res = subprocess.run(_cli("models"), capture_output=True, text=True, timeout=120)
    assert res.returncode == 0
    for name, model in REGISTRY.items():
        if ":" in name:
            continue
        line = next(l for l in res.stdout.splitlines() if l.split() and l.split()[0] == name)
        for p in model.params:
            assert p.name in line
