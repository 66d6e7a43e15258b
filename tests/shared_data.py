"""Where the tests find the project's shared data (NBRDF networks, published fits), read in place: the folder
`brdffit.data.shared_data_path` names (`BRDFFIT_SHARED_DATA`, else ../shared/data beside the repository root).
A test that needs it calls `need_shared` (or takes a fixture of tests/conftest.py), which skips it with the path
it looked at when the data is absent."""

from __future__ import annotations

from pathlib import Path

import pytest

from brdffit.data import SHARED_DATA_MISSING, shared_data_path

SHARED_DATA = shared_data_path()
NBRDF_DIR = SHARED_DATA / "merl_nbrdf"
PUBLISHED_DIR = SHARED_DATA / "published_fits"


def need_shared(path: Path) -> Path:
    """`path` (a file or folder under the shared data), or skip the test, saying where it was looked for."""
    if not path.exists():
        pytest.skip(f"{path} not found: {SHARED_DATA_MISSING}")
    return path
