"""Shared test helpers.

The project's shared data (`shared/` beside the repository root: NBRDF networks, published fits) is read in
place, never copied into the repository; tests that need it use the fixtures below, which skip with a clear
reason on a machine that lacks it.
"""

from pathlib import Path

import pytest

import brdffit

brdffit.enable_x64()  # the numerics under test run in float64 (brdffit.precision)

SHARED = Path(__file__).resolve().parents[2] / "shared"
SHARED_DATA = SHARED / "data"
NBRDF_DIR = SHARED_DATA / "merl_nbrdf"
PUBLISHED_DIR = SHARED_DATA / "published_fits"


def _need(path: Path) -> Path:
    if not path.is_dir():
        pytest.skip(f"shared data not found at {path} (the folder beside the repository root)")
    return path


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    return _need(SHARED)


@pytest.fixture(scope="session")
def nbrdf_dir() -> Path:
    """../shared/data/merl_nbrdf: the NBRDF networks of the 100 MERL materials."""
    return _need(NBRDF_DIR)


@pytest.fixture(scope="session")
def published_dir() -> Path:
    """../shared/data/published_fits: the published per-material fits (.fit)."""
    return _need(PUBLISHED_DIR)
