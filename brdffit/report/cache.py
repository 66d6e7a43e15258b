"""What a report computes after its fits, kept as it is made: the standard-set scores and the sphere renders
(docs/cli.md, "brdffit report": resuming).

The fits resume from `<out>/params.jsonl`; the scoring of every fit and published parameter set on the standard
set and the converged sphere renders come after them and take most of a rebuild's time (on the 100 NBRDFs:
11 min of scoring and 34 min of renders in reports/merl-nbrdf's build of 2026-12-20). They are written to
`<out>/.cache/` as each one is done — one line per scored item in `scores.jsonl`, one `.npy` HDR image per
render under `renders/` — so an interrupted build loses at most the item in progress, and a rebuild with new
prose, figures or one more model recomputes only what is new.

Each item is keyed by a SHA-256 of everything its value depends on: the model and its params (full precision),
the set or render settings, the data's identity (its file's path, size and modification time; a synthetic
target's name) and a digest of the source files that compute it (`NUMERICS`, and for renders `RENDERED`:
models, terms, metrics, the measurement sets, the data readers, the renderer). Any edit to those files, a new
brdffit, JAX or numpy version, or a touched data file gives new keys, so a stale value is never read; editing
the report's text or figures (brdffit/report) keeps them. Delete `<out>/.cache` to start afresh.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import numpy as np

CACHE_DIR = ".cache"

#: the package's files (relative to brdffit/) whose code computes a score
NUMERICS = ("models", "terms", "data", "metrics.py", "measure.py", "measure_aniso.py", "merl_grid.py",
            "geometry.py", "precision.py", "spectral.py", "report/scoring.py")
#: ... and a sphere render
RENDERED = NUMERICS + ("render",)


@functools.cache
def code_digest(parts: tuple[str, ...]) -> str:
    """SHA-256 over the `.py` and `.csv` files under brdffit/<part> for each part (paths and contents), with the
    brdffit, JAX and numpy versions."""
    import jax

    import brdffit

    root = Path(brdffit.__file__).resolve().parent
    h = hashlib.sha256(f"{brdffit.__version__} {jax.__version__} {np.__version__}".encode())
    for part in parts:
        p = root / part
        files = sorted(q for q in p.rglob("*") if q.suffix in (".py", ".csv")) if p.is_dir() else [p]
        for f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def data_identity(material) -> dict:
    """What identifies a material's data: its name, source and, for a file, the file's size and modification
    time (a synthetic target's data is made by code, covered by `code_digest`)."""
    ident = {"name": material.name, "source": str(material.source)}
    try:
        st = os.stat(material.source)
        ident.update(size=st.st_size, mtime_ns=st.st_mtime_ns)
    except (OSError, TypeError, ValueError):
        pass
    return ident


def item_key(**fields) -> str:
    """The SHA-256 of `fields` as canonical JSON (floats at full precision)."""
    text = json.dumps(fields, sort_keys=True, default=_plain, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(x):
    return x.tolist() if hasattr(x, "tolist") else repr(x)  # numpy and JAX arrays and scalars


class ScoreCache:
    """`<dir>/scores.jsonl`: key -> list of floats, appended and flushed as each value is made. A last line cut off
    by an interruption is ignored (and later rewritten)."""

    def __init__(self, directory: Path | str):
        self.path = Path(directory) / "scores.jsonl"
        self._values: dict[str, list[float]] = {}
        text = self.path.read_text(encoding="utf-8") if self.path.is_file() else ""
        self._cut = bool(text) and not text.endswith("\n")  # the last line was cut off: start a new one
        if text:
            for line in text.splitlines():
                try:
                    rec = json.loads(line)
                    self._values[rec["key"]] = [float(v) for v in rec["values"]]
                except (ValueError, KeyError, TypeError):
                    continue
        self.hits = 0
        self.new = 0

    def get_or_make(self, make, about: dict, **fields) -> list[float]:
        """The values keyed by `fields` (with the digest of `NUMERICS`), else `make()`'s, written with `about`."""
        key = item_key(**fields, code=code_digest(NUMERICS))
        hit = self.get(key)
        if hit is None:
            hit = [float(v) for v in make()]
            self.put(key, hit, **about)
        return hit

    def get(self, key: str) -> list[float] | None:
        v = self._values.get(key)
        if v is not None:
            self.hits += 1
        return v

    def put(self, key: str, values, **about) -> None:
        vals = [float(v) for v in values]
        self._values[key] = vals
        self.new += 1
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write("\n" if self._cut else "")
            self._cut = False
            fh.write(json.dumps({"key": key, **about, "values": vals}) + "\n")
            fh.flush()


class RenderCache:
    """`<dir>/renders/<key>.npy`: one HDR image per key, written through a temporary file so that a file present
    is a whole image."""

    def __init__(self, directory: Path | str):
        self.dir = Path(directory) / "renders"
        self.hits = 0
        self.new = 0

    def get_or_make(self, make, **fields) -> np.ndarray:
        """The image keyed by `fields` (with the digest of `RENDERED`), else `make()`'s, written."""
        key = item_key(**fields, code=code_digest(RENDERED))
        img = self.get(key)
        if img is None:
            img = make()
            self.put(key, img)
        return img

    def get(self, key: str) -> np.ndarray | None:
        path = self.dir / f"{key}.npy"
        if not path.is_file():
            return None
        try:
            img = np.load(path, allow_pickle=False)
        except (OSError, ValueError):
            return None
        self.hits += 1
        return img

    def put(self, key: str, image) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.dir / f".{key}.{os.getpid()}.tmp.npy"
        np.save(tmp, np.asarray(image), allow_pickle=False)  # its own dtype: a cached render is the render
        os.replace(tmp, self.dir / f"{key}.npy")
        self.new += 1
