"""MERL `.binary` BRDF tables (Matusik, Pfister, Brand, McMillan 2003, "A Data-Driven Reflectance Model").

File format (docs/formats.md): three little-endian int32 dims (90, 90, 180) = (θh, θd, φd) bins, then 3·N
little-endian float64 values, all R, then all G, then all B, flat index `phi_d + 180·(theta_d + 90·theta_h)`.
Physical values (1/sr) are the file's numbers times 1/1500, 1.15/1500, 1.66/1500 for R, G, B.

Bins: the grid geometry (bin counts, centres, the flat index, the bin of a direction pair, φd folded into
[0, π) by reciprocity, indices clamped) lives in `brdffit.merl_grid`; this module reads, writes and looks up
tables on it.

Invalid bins: a bin is invalid when any channel is negative (MERL's mark for an unmeasured bin) or not finite
(NaN, ±inf: treated the same way, never propagated). A `MerlTable` keeps the file's numbers exactly as they
are, invalid ones included, so a round trip is bit-identical; `MerlTable.valid` is the mask, and `lookup`,
`MerlTable.masked()` and `Material.sample` return NaN (all three channels) in invalid bins.
"""

from __future__ import annotations

import functools
import os
import tempfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.data.material import Material
from brdffit.errors import DataError
from brdffit.geometry import above
from brdffit.merl_grid import DIMS, N_BINS, N_PD, N_TD, N_TH, bin_centre_directions, bin_index

SHAPE = (3, N_TH, N_TD, N_PD)
HEADER_BYTES = 12
FILE_BYTES = HEADER_BYTES + 3 * N_BINS * 8
# Per-channel scale from the file's numbers to 1/sr (Matusik et al. 2003 reference reader).
SCALE = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])
INVALID_RAW = -1.0  # what `from_values` / `model_to_merl` write for a bin without a value

_EXPECTED = (
    f"a MERL .binary file: 12-byte header of three little-endian int32 dims {DIMS}, "
    f"then 3x{N_BINS} float64 values ({FILE_BYTES} bytes in all)"
)


# ------------------------------------------------------------------------------------------------ the table
def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _invert_scale(values: np.ndarray) -> np.ndarray:
    """File numbers r with r·scale == values wherever such a float64 exists (else the nearest one).

    r = v / s alone is not always exact (v/s·s may be 1 ulp off v), so where it misses, the neighbours of
    v / s are tried too. Non-finite values stay as they are.
    """
    s = np.broadcast_to(SCALE[:, None, None, None], values.shape)
    r = values / s
    with np.errstate(invalid="ignore"):
        miss = np.flatnonzero(np.isfinite(values) & (r * s != values))
    v, sm, best = values.flat[miss], s.flat[miss], r.flat[miss]
    err = np.abs(best * sm - v)
    for cand in (np.nextafter(best, np.inf), np.nextafter(best, -np.inf)):
        e = np.abs(cand * sm - v)
        better = e < err
        best = np.where(better, cand, best)
        err = np.minimum(err, e)
    r.flat[miss] = best
    return r


@dataclass(frozen=True, eq=False)
class MerlTable:
    """A MERL table: `raw` holds the file's numbers (3, 90, 90, 180) float64, unscaled and unchanged.

    `values` = raw × (1/1500, 1.15/1500, 1.66/1500) per channel, in 1/sr; invalid bins (negative or
    non-finite in any channel) keep their number there; `valid` (90, 90, 180) marks the usable bins and
    `masked()` returns values with NaN in the invalid ones. Arrays are read-only. Build one from physical
    values with `MerlTable.from_values` (stored as the nearest numbers a file holds exactly, ≤ 1 ulp off).
    """

    raw: np.ndarray
    name: str = ""

    def __post_init__(self):
        raw = np.asarray(self.raw, dtype=np.float64)
        if raw.shape != SHAPE:
            raise DataError(f"MERL table {self.name or '(unnamed)'}: shape {raw.shape}, expected {SHAPE}")
        object.__setattr__(self, "raw", _readonly(np.array(raw, copy=True)))

    @classmethod
    def from_values(cls, values, name: str = "") -> MerlTable:
        """Table holding physical values (3, 90, 90, 180) in 1/sr; NaN or negative marks an invalid bin."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != SHAPE:
            raise DataError(
                f"MERL table {name or '(unnamed)'}: values shape {values.shape}, expected {SHAPE}"
            )
        return cls(_invert_scale(values), name=name)

    @cached_property
    def values(self) -> np.ndarray:
        return _readonly(self.raw * SCALE[:, None, None, None])

    @cached_property
    def valid(self) -> np.ndarray:
        v = self.values
        return _readonly(np.all(np.isfinite(v) & (v >= 0), axis=0))

    def masked(self) -> np.ndarray:
        """Values (3, 90, 90, 180) with NaN in every channel of an invalid bin."""
        return np.where(self.valid[None], self.values, np.nan)

    @cached_property
    def flat(self) -> jax.Array:
        """(90·90·180, 3) jnp array of masked values, indexed by the flat MERL index (used by lookups)."""
        return jnp.asarray(self.masked().reshape(3, N_BINS).T)

    def at(self, index) -> jax.Array:
        """Masked values (..., 3) at flat MERL indices (exact bin lookups, e.g. `MeasurementSet.index`)."""
        return self.flat[jnp.asarray(index)]


def lookup(table: MerlTable, wi, wo) -> jax.Array:
    """Table value (..., 3) in 1/sr for direction pairs (..., 3): nearest bin (docs/formats.md indices, φd folded
    into [0, π), clamped), NaN in invalid bins, 0 where either direction is below the horizon. JAX-traceable.
    """
    return _lookup(table.flat, jnp.asarray(wi), jnp.asarray(wo))


@jax.jit
def _lookup(flat, wi, wo):
    f = flat[bin_index(wi, wo)]
    return jnp.where(above(wi, wo)[..., None], f, 0.0)


# ---------------------------------------------------------------------------------------------------- I/O
def _looks_like_text(head: bytes) -> bool:
    return len(head) > 0 and all(32 <= b < 127 or b in (9, 10, 13) for b in head)


def read_merl(path) -> MerlTable:
    """Read a MERL `.binary` file (Matusik et al. 2003). Raises `DataError` naming the file and what was
    expected for an empty, truncated, oversized, wrong-dims or non-MERL file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise DataError(f"{path}: cannot read MERL file ({e.strerror or e})") from None
    size = len(data)
    if size == 0:
        raise DataError(f"{path}: empty file; expected {_EXPECTED}")
    if size < HEADER_BYTES:
        raise DataError(f"{path}: truncated header ({size} bytes); expected {_EXPECTED}")
    dims = tuple(int(d) for d in np.frombuffer(data, dtype="<i4", count=3))
    if dims != DIMS:
        if _looks_like_text(data[:256]):
            raise DataError(f"{path}: not a MERL file (it starts with text); expected {_EXPECTED}")
        if not all(0 < d <= 100_000 for d in dims):
            raise DataError(
                f"{path}: not a MERL file (header {dims} is not three bin counts); expected {_EXPECTED}"
            )
        raise DataError(f"{path}: wrong header dims {dims}; expected {DIMS} (θh, θd, φd bins)")
    if size < FILE_BYTES:
        raise DataError(f"{path}: truncated: {size} bytes, expected {FILE_BYTES} for dims {DIMS}")
    if size > FILE_BYTES:
        raise DataError(f"{path}: wrong size: {size} bytes, expected {FILE_BYTES} for dims {DIMS}")
    raw = np.frombuffer(data, dtype="<f8", offset=HEADER_BYTES).astype(np.float64).reshape(SHAPE)
    return MerlTable(raw, name=path.stem)


def write_merl(path, table) -> Path:
    """Write a `MerlTable` (or physical values (3, 90, 90, 180)) as a MERL `.binary`; reading it back gives
    a bit-identical table. Written to a temporary name and renamed, so a crash leaves no half-written file."""
    if not isinstance(table, MerlTable):
        table = MerlTable.from_values(table)
    path = Path(path)
    payload = np.asarray(DIMS, dtype="<i4").tobytes() + table.raw.astype("<f8").tobytes()
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# ------------------------------------------------------------------------------------------- model export
def model_to_merl(model, params, name: str = "", chunks: int = 10) -> MerlTable:
    """Resample a model at every bin centre (φh = 0) into a MERL table, so a fit can be exported as `.binary`.

    `params`: a params dict or plain numbers/lists (through `model.params_from`). Bins with a direction below
    the horizon, or where the model is not finite, are stored as invalid (-1 in the file, MERL's mark).
    """
    params = model.params_from(params)
    wi, wo = bin_centre_directions()
    ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    ev = jax.jit(model.eval)
    step = -(-N_BINS // chunks)
    # a few equal chunks (bounded memory); the last one is padded so there is a single compilation
    parts = []
    for s in range(0, N_BINS, step):
        a, b = wi[s : s + step], wo[s : s + step]
        n = a.shape[0]
        if n < step:
            a, b = (
                jnp.pad(a, ((0, step - n), (0, 0)), mode="edge"),
                jnp.pad(b, ((0, step - n), (0, 0)), mode="edge"),
            )
        parts.append(np.asarray(ev(params, a, b))[:n])
    f = np.concatenate(parts).T.reshape(SHAPE)
    good = ok.reshape(SHAPE[1:])[None] & np.isfinite(f)
    raw = np.where(good, _invert_scale(np.where(good, f, 0.0)), INVALID_RAW)
    return MerlTable(raw, name=name)


def merl_material(path):
    """A `Material` (kind "merl") for a MERL `.binary`. The header and size are checked now; the 35 MB table
    is read on first use (and shared by a small cache), so listing a directory of materials stays cheap."""
    path = Path(path)
    check_merl_header(path)

    def table():
        return _cached_table(str(path.resolve()), path.stat().st_mtime_ns)

    def evaluate(wi, wo):
        return lookup(table(), wi, wo)

    def sampler(mset):
        return table().at(mset.index)

    return Material(name=path.stem, source=str(path), kind="merl", evaluate=evaluate, sampler=sampler)


def check_merl_header(path) -> None:
    """Raise `DataError` unless `path` has a MERL header with dims (90, 90, 180) and the matching size."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(256)
    except OSError as e:
        raise DataError(f"{path}: cannot read MERL file ({e.strerror or e})") from None
    if size == 0 or size < HEADER_BYTES or size != FILE_BYTES or head[:HEADER_BYTES] != _HEADER:
        read_merl(path)  # produces the specific message
        raise DataError(f"{path}: not a MERL file; expected {_EXPECTED}")  # pragma: no cover


_HEADER = np.asarray(DIMS, dtype="<i4").tobytes()


@functools.lru_cache(maxsize=4)
def _cached_table(path: str, mtime_ns: int) -> MerlTable:
    return read_merl(path)
