"""Shared test helpers.

The project's shared data (NBRDF networks, published fits: `shared/data` beside the repository root, or the
folder `BRDFFIT_SHARED_DATA` names, `brdffit.data.shared_data_path`) is read in place, never copied into the
repository; tests that need it use the fixtures below, which skip with a clear reason on a machine that lacks it.
"""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest


def _legacy_cpu_runtime() -> None:
    """Run the suite on XLA's legacy CPU runtime where this jaxlib still has it.

    Measured on the 2-core machine (SGD's registry recovery test): XLA compilation of the fit's program 54 s →
    32 s and its run 7.7 s → 2.3 s; the suite is dominated by compiling small programs and running them on small
    measurement sets, where the legacy runtime's lower per-op overhead shows. Numerics are the same programs.
    The flag is deprecated, and an unknown XLA flag aborts the process, so it is probed once in a subprocess and
    set only if accepted; `BRDFFIT_TEST_XLA_RUNTIME=default` turns this off. The package itself never sets it
    (users get the default runtime). jaxlib 0.10, which CI installs today, accepts the flag, but XLA warns
    that it "is no longer supported": the measurement above was made on an older jaxlib that still had the
    legacy runtime (as the lowest versions `.ci/lowest` installs may). On jaxlib 0.10 it changes nothing:
    the four slowest recovery tests (sgd, epd, student-t, he; `-n 2`) took 83 and 80 s with
    `BRDFFIT_TEST_XLA_RUNTIME=default` and 85 and 85 s with the flag, alternating (2026-12-24)."""
    flag = "--xla_cpu_use_thunk_runtime=false"
    if os.environ.get("BRDFFIT_TEST_XLA_RUNTIME") == "default" or "thunk_runtime" in os.environ.get("XLA_FLAGS", ""):
        return
    env = {**os.environ, "XLA_FLAGS": f"{os.environ.get('XLA_FLAGS', '')} {flag}".strip()}
    probe = subprocess.run([sys.executable, "-c", "import jax.numpy as j; j.zeros(1).block_until_ready()"],
                           env=env, capture_output=True, timeout=120)
    if probe.returncode == 0:
        os.environ["XLA_FLAGS"] = env["XLA_FLAGS"]


_legacy_cpu_runtime()  # before jax is imported (XLA reads XLA_FLAGS when the CPU client starts)
# the command line keeps compiled programs in ~/.cache (brdffit.compile_cache); the suite writes nothing there
# (tests/test_compile_cache.py gives the cache a directory of its own)
os.environ["BRDFFIT_COMPILE_CACHE"] = "off"

from shared_data import NBRDF_DIR, PUBLISHED_DIR, need_shared  # noqa: E402

import brdffit  # noqa: E402

brdffit.enable_x64()  # the numerics under test run in float64 (brdffit.precision)


def _suite_compile_cache() -> bool:
    """One persistent compilation cache (brdffit.compile_cache) for the whole run, in a temporary directory that
    the controlling process creates, its xdist workers inherit (by environment variable) and
    `pytest_unconfigure` removes: a program that several tests compile — the same fit program reached through
    `fit_material`, the command line and the report, in either worker — is compiled once and loaded after that
    (with the same results: the cache holds the compiled program of the same computation). Nothing is written
    to the user's cache (~/.cache stays off, above). Returns whether this process created the directory."""
    owner = os.environ.get(_SUITE_CACHE) is None
    if owner:
        os.environ[_SUITE_CACHE] = tempfile.mkdtemp(prefix="brdffit-suite-xla-")
    from brdffit import compile_cache

    compile_cache.enable(os.environ[_SUITE_CACHE])
    return owner


_SUITE_CACHE = "BRDFFIT_TEST_SUITE_XLA_CACHE"
_OWNS_SUITE_CACHE = _suite_compile_cache()


def pytest_unconfigure(config):
    if _OWNS_SUITE_CACHE:
        shutil.rmtree(os.environ[_SUITE_CACHE], ignore_errors=True)


@pytest.fixture(scope="session")
def nbrdf_dir() -> Path:
    """<shared data>/merl_nbrdf: the NBRDF networks of the 100 MERL materials."""
    return need_shared(NBRDF_DIR)


@pytest.fixture(scope="session")
def published_dir() -> Path:
    """<shared data>/published_fits: the published per-material fits (.fit)."""
    return need_shared(PUBLISHED_DIR)
