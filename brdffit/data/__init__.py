"""Reflectance data readers (docs/formats.md).

- `material`: `Material`, one reflectance target behind one interface (what every loader returns).
- `merl`: MERL `.binary` tables (Matusik et al. 2003): read, write, bin lookups, export of a model.
- `nbrdf`: neural BRDF networks in Keras HDF5 (Sztrajman et al. 2021), evaluated in JAX.
- `published`: the per-material fits published by Ngan et al. 2005 (and Löw 2012, Bagher 2012) as `.fit` text.
- `synthetic`: the synthetic bank of targets built from models outside the fitted family.
- `sources`: `load_materials(specs)`, the one entry point the CLI uses for DATA arguments.

The project's shared data (`../shared/data` beside the repository root) is read in place, never copied.
`shared_data_dir()` finds it; the environment variable `BRDFFIT_SHARED_DATA` overrides the location.
"""

from __future__ import annotations

import os
from pathlib import Path

# brdffit/data/__init__.py -> parents: data, brdffit, <repo>, <beside the repo>
_DEFAULT_SHARED_DATA = Path(__file__).resolve().parents[3] / "shared" / "data"


#: What a script says when `shared_data_dir()` finds nothing.
SHARED_DATA_MISSING = "no shared data (../shared/data beside the repository, or BRDFFIT_SHARED_DATA)"


def shared_data_path() -> Path:
    """Where the shared data folder (`merl_nbrdf/`, `published_fits/`) is looked for: `BRDFFIT_SHARED_DATA`, else
    ../shared/data beside the repository; it may not exist (`shared_data_dir`)."""
    env = os.environ.get("BRDFFIT_SHARED_DATA")
    return Path(env) if env else _DEFAULT_SHARED_DATA


def shared_data_dir() -> Path | None:
    """The shared data folder (`shared_data_path`), or None when this machine lacks it."""
    path = shared_data_path()
    return path if path.is_dir() else None
