"""The command line's persistent compilation cache (brdffit.compile_cache, docs/cli.md "Compilation cache"):
a second run loads the fit program from disk instead of compiling it, with the same results; `off` writes
nothing; an unusable directory is no error."""

from __future__ import annotations

import json
import os
import subprocess
import sys

# one run of the command line in a fresh process, then how many programs it loaded from the cache
_RUN = (
    "import sys; from brdffit import compile_cache; from brdffit.cli import main; "
    "rc = main(sys.argv[1:]); print('CACHE-HITS', compile_cache.hits()); sys.exit(rc)"
)


def _run(cache, *argv):
    env = {**os.environ, "BRDFFIT_COMPILE_CACHE": str(cache)}
    res = subprocess.run([sys.executable, "-c", _RUN, *argv], capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stderr
    return int(res.stdout.split("CACHE-HITS")[-1])


def _fit(tmp_path, name, cache):
    out = tmp_path / f"{name}.jsonl"
    hits = _run(cache, "fit", "synthetic:chalk", "--model", "ward", "--quick", "--out", str(out))
    (line,) = out.read_text().splitlines()
    return json.loads(line), hits


def _report(tmp_path, name, cache):
    out = tmp_path / name
    hits = _run(cache, "report", "synthetic:chalk", "--model", "ward", "--quick", "--no-render",
                "--out", str(out))
    (line,) = (out / "params.jsonl").read_text().splitlines()
    return json.loads(line), hits, (out / "index.md").read_text()


def test_second_run_loads_the_fit_program_from_the_cache(tmp_path):
    cache = tmp_path / "xla"
    first, hits1, doc1 = _report(tmp_path, "a", cache)
    entries = sorted(p.name for p in cache.iterdir())
    assert hits1 == 0 and any(e.startswith("jit_batch") for e in entries), entries  # the fit program was written
    second, hits2, doc2 = _report(tmp_path, "b", cache)
    assert hits2 >= 1  # ... and loaded, not compiled again
    after = sorted(p.name for p in cache.iterdir())
    # the fit program was not compiled and written again; a small program (a score) whose first compilation
    # took just under MIN_COMPILE_SECONDS may be written by the second run, so only the first run's entries and
    # the fit programs are compared
    assert set(entries) <= set(after), (entries, after)
    assert [e for e in after if e.startswith("jit_batch")] == [e for e in entries if e.startswith("jit_batch")]
    assert second["params"] == first["params"] and second["error"] == first["error"]
    # the report's timing says that its programs came from the cache (so its seconds are not a cold build's)
    assert "loaded from the compilation cache" not in doc1
    assert f"{hits2} compiled programs were loaded from the compilation cache" in doc2


def test_off_writes_nothing_and_a_bad_directory_is_no_error(tmp_path, monkeypatch):
    import jax

    from brdffit import compile_cache

    suite_dir = jax.config.jax_compilation_cache_dir  # the suite's own cache (tests/conftest.py), set aside here
    jax.config.update("jax_compilation_cache_dir", None)
    try:
        for off in ("off", "0", "no", "false", "none", "OFF", " "):
            monkeypatch.setenv("BRDFFIT_COMPILE_CACHE", off)
            assert compile_cache.default_dir() is None
            assert compile_cache.enable() is None and not jax.config.jax_compilation_cache_dir  # JAX gets none
    finally:
        jax.config.update("jax_compilation_cache_dir", suite_dir)
    monkeypatch.setenv("BRDFFIT_COMPILE_CACHE", str(tmp_path / "here"))
    assert compile_cache.default_dir() == tmp_path / "here"
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    row, hits = _fit(tmp_path, "c", blocker / "xla")  # mkdir fails: the fit runs without a cache
    assert hits == 0 and row["converged"]
