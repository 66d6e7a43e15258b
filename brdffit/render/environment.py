"""HDR environment maps: radiance from every direction as a latitude-longitude image, importance-sampled.

An environment is an (H, W, 3) linear-RGB image in the latitude-longitude layout of Mitsuba 3's `envmap`
emitter, so that one array means the same light in both renderers (tests/test_render_environment.py checks
the lookup against Mitsuba's):

- row i lies at polar angle θ_i = i π/(H − 1) from +y (row 0 the zenith, row H − 1 the nadir: rows are grid
  vertices), column j at azimuth φ_j = 2π (j + ½)/W, periodic;
- the direction of (θ, φ) is d = (sin φ sin θ, cos θ, −cos φ sin θ) in the map's frame, which is the world
  frame turned by `rotation_deg` about +y (Mitsuba: `to_world = rotate([0, 1, 0], rotation_deg)`);
- between vertices the radiance is bilinear in (u, v) = (φ/2π, θ/π).

Light sampling (PBRT 3rd ed. §14.2.4, with the cells of the bilinear lookup instead of texels): each cell
[θ_i, θ_i+1] × [φ_j, φ_j+1] is drawn with probability ∝ (mean luminance of its four vertices) × (its solid
angle), then a direction uniformly in solid angle inside it (uniform in φ and in cos θ). The density is
p(ω) = P_cell / Ω_cell — piecewise constant, positive wherever the radiance is, so the estimator is unbiased;
with the cosine and BRDF-lobe samples it is combined by MIS in `brdffit.render.trace`. A constant map
(`constant`, the white furnace) has no light sampling: cosine and BRDF sampling are already ideal for it.

Sources of maps: `constant(L)`; the procedural `studio()` and `sky()` of `brdffit.render.procedural`
(docs/rendering.md); `from_file(path)` for a user's lat-long `.exr` / `.hdr`; `from_function(fn, H)` to
rasterise any radiance function of direction.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.errors import BrdffitError
from brdffit.render import fastmath
from brdffit.render.vec import V

F32 = jnp.float32
SUN_DIRECTION = (-0.5, 0.75, 0.6)  # the default sun (upper left, in front of the sphere-grid camera)
LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 luminance (the weights of the sampling density)


class EnvironmentMapError(BrdffitError):
    """A map that is not a finite, non-negative lat-long RGB image."""


@dataclass(frozen=True, eq=False)
class Environment:
    """A lat-long HDR map (H, W, 3), turned by `rotation_deg` about +y. Compared by identity (the compiled
    render passes key on it; its arrays are inputs of the pass, see `tables`)."""

    image: np.ndarray
    rotation_deg: float = 0.0
    name: str = "map"
    _tables: tuple = field(init=False, repr=False, default=())

    def __post_init__(self):
        img = np.asarray(self.image, np.float32)
        if img.ndim != 3 or img.shape[2] < 3 or img.shape[0] < 2 or img.shape[1] < 1:
            raise EnvironmentMapError(f"environment {self.name!r}: expected an (H ≥ 2, W, 3) image, got {img.shape}")
        img = np.ascontiguousarray(img[..., :3])
        if not np.all(np.isfinite(img)) or img.min() < 0:
            raise EnvironmentMapError(f"environment {self.name!r}: radiance must be finite and ≥ 0")
        img.setflags(write=False)
        object.__setattr__(self, "image", img)
        object.__setattr__(self, "_tables", _build_tables(img))

    # ---- properties

    @property
    def height(self) -> int:
        return self.image.shape[0]

    @property
    def width(self) -> int:
        return self.image.shape[1]

    @functools.cached_property
    def is_constant(self) -> bool:
        return bool(np.all(self.image == self.image[:1, :1]))

    @functools.cached_property
    def is_black(self) -> bool:
        return not bool(self.image.max() > 0)

    @property
    def samples_light(self) -> bool:
        """Whether the tracer draws light samples from the map (not for constant maps)."""
        return not self.is_constant

    def tables(self) -> tuple:
        """The arrays the compiled pass reads (inputs of it, not constants): padded image (H·(W+1), 3), the
        cell density (C,), the rows' CDF (H − 1,) and the cells' CDF in each row ((H − 1)·W,)."""
        return self._tables

    # ---- frames

    def _rot(self):
        a = math.radians(self.rotation_deg)
        return math.cos(a), math.sin(a)

    def _to_map(self, w: V) -> V:
        c, s = self._rot()  # world = R_y(a) map  =>  map = R_y(−a) world
        return V(c * w.x - s * w.z, w.y, s * w.x + c * w.z) if s or c != 1.0 else w

    def _to_world(self, w: V) -> V:
        c, s = self._rot()
        return V(c * w.x + s * w.z, w.y, -s * w.x + c * w.z) if s or c != 1.0 else w

    def _uv(self, w: V):
        m = self._to_map(w)
        u = fastmath.atan2(m.x, -m.z) * F32(0.5 / np.pi)
        u = u - jnp.floor(u)
        v = fastmath.atan2(jnp.sqrt(m.x * m.x + m.z * m.z), m.y) * F32(1.0 / np.pi)  # θ = arccos(m.y) for unit m
        return u, v

    def _cell(self, u, v, H=None, W=None):
        """Cell (row i, column j) and bilinear weights of (u, v) in a lat-long grid of H rows and W columns
        (default: the map's)."""
        H, W = (self.height, self.width) if H is None else (H, W)
        x = u * W - 0.5
        x = x - jnp.floor(x / W) * W  # periodic, in [0, W)
        y = v * (H - 1)
        j = jnp.clip(jnp.floor(x), 0, W - 1).astype(jnp.int32)
        i = jnp.clip(jnp.floor(y), 0, H - 2).astype(jnp.int32)
        return i, j, x - j.astype(F32), jnp.clip(y - i.astype(F32), 0.0, 1.0)

    # ---- radiance

    def radiance(self, w: V, tables=None) -> V:
        """RGB radiance arriving from the world direction w (a `V`), bilinear in the map; `tables` are the
        traced `tables()` inside a compiled pass (default: this map's, as constants)."""
        if self.is_constant:
            return _rgb_like(self.image[0, 0], w)
        return self._lookup(w, tables or self._tables, False)[0]

    def radiance_and_pdf(self, w: V, tables=None):
        """(`radiance`, `light_pdf`) at w, sharing the computation of w's cell."""
        return self._lookup(w, tables or self._tables, True)

    def _lookup(self, w: V, tables, with_pdf: bool):
        """The bilinear radiance at w and (with_pdf) the light-sampling density of its cell. The four vertices are
        read in a `fori_loop`, so that w's cell is computed once and read by each vertex's gather (XLA fuses an
        index computation into every gather that reads it; a loop's operands are materialised; docs/rendering.md,
        "Speed of the compiled pass")."""
        return self._bilinear(w, tables[0], self.height, tables[1] if with_pdf else None)

    def _bilinear(self, w: V, flat, H: int, dens=None):
        """Bilinear lookup at w of a padded (H·(W + 1), 3) lat-long table of the map's W columns, and (with `dens`)
        the map's light-sampling density of w's cell (`_lookup`)."""
        img = flat.reshape(H, self.width + 1, 3)
        with_pdf = dens is not None
        i, j, fx, fy = self._cell(*self._uv(w), H, self.width)

        def vertex(k, acc):
            rgb, pdf = acc
            di, dj = k // 2, k % 2
            wk = jnp.where(dj == 1, fx, 1.0 - fx) * jnp.where(di == 1, fy, 1.0 - fy)
            rgb = rgb + wk[..., None] * img.at[i + di, j + dj].get(mode="promise_in_bounds")
            if with_pdf:  # the cell's density, gathered in the loop too (its cell is materialised), kept at k = 0
                pdf = pdf + jnp.where(k == 0, dens.at[i * self.width + j].get(mode="promise_in_bounds"), 0.0)
            return rgb, pdf

        rgb, pdf = jax.lax.fori_loop(0, 4, vertex, (jnp.zeros(i.shape + (3,), F32), jnp.zeros(i.shape, F32)))
        return V.of(rgb), pdf

    def radiance_array(self, w):
        """Radiance (..., 3) for world directions (..., 3)."""
        return self.radiance(V.of(jnp.asarray(w, F32))).array()

    # ---- light sampling

    def sample_light(self, u0, u1, tables=None) -> V:
        """A world direction from the map's light-sampling density by inversion of its two cumulative
        distributions (PBRT 3rd ed. §13.6.7): u0 picks the row band (marginal), u1 the cell in it
        (conditional), and the remainders of both inside the chosen intervals place the direction uniformly in
        solid angle inside the cell. The map (u0, u1) → ω is monotone in each coordinate, so a stratified
        pair of sample numbers gives stratified directions."""
        rows, cond = (tables or self._tables)[2:4]
        H, W = self.height, self.width
        i = _count_le(rows, 0, H - 1, u0)
        r0 = jnp.where(i > 0, rows[jnp.maximum(i - 1, 0)], 0.0)
        a = jnp.clip((u0 - r0) / jnp.maximum(rows[i] - r0, 1e-30), 0.0, 1.0)
        j = _count_le(cond, i * W, W, u1)
        k = i * W + j
        c0 = jnp.where(j > 0, cond[jnp.maximum(k - 1, 0)], 0.0)
        b = jnp.clip((u1 - c0) / jnp.maximum(cond[k] - c0, 1e-30), 0.0, 1.0)
        u = (j.astype(F32) + 0.5 + b) / W
        t = F32(np.pi / (H - 1))
        cos0 = fastmath.cos(i.astype(F32) * t)
        cos1 = fastmath.cos((i + 1).astype(F32) * t)
        cz = cos0 + (cos1 - cos0) * a
        sz = jnp.sqrt(jnp.maximum(0.0, 1.0 - cz * cz))
        sin_phi, cos_phi = fastmath.sincos_turns(u)  # φ = 2πu
        return self._to_world(V(sin_phi * sz, cz, -cos_phi * sz))

    # ---- irradiance (the tracer's control variate, docs/rendering.md "Environment lighting of a lone sphere")

    @functools.cached_property
    def irradiance_table(self) -> np.ndarray:
        """E(n) = ∫ L(ω) max(0, n·ω) dω for normals n on a lat-long grid of `IRRADIANCE_ROWS` rows and the map's
        columns (its layout and frame), as a padded (rows·(W + 1), 3) float32 array (`irradiance`). Computed once
        per map, in float64 (`irradiance_grid`)."""
        e = irradiance_grid(self.image, IRRADIANCE_ROWS)
        padded = np.concatenate([e, e[:, :1]], axis=1)
        return np.asarray(padded.reshape(-1, 3), np.float32)

    def irradiance(self, n: V, table=None) -> V:
        """The irradiance E(n) (RGB) that the map gives a surface with world normal n when nothing occludes its
        hemisphere: bilinear in `irradiance_table` (`table`: that table traced as an input of a compiled pass);
        π L exactly for a constant map."""
        if self.is_constant:
            return _rgb_like(np.pi * self.image[0, 0].astype(np.float64), n)
        table = jnp.asarray(self.irradiance_table) if table is None else table
        return self._bilinear(n, table, IRRADIANCE_ROWS)[0]

    def light_pdf(self, w: V, tables=None):
        """Solid-angle density of `sample_light` at the world direction w."""
        dens = (tables or self._tables)[1]
        i, j, _, _ = self._cell(*self._uv(w))
        return dens.at[i * self.width + j].get(mode="promise_in_bounds")


def _rgb_like(c, w: V) -> V:
    """The constant RGB c (float32) as a `V` of w's shape (a constant map's lookups)."""
    z = jnp.zeros_like(w.x)
    return V(F32(c[0]) + z, F32(c[1]) + z, F32(c[2]) + z)


#: Rows of `Environment.irradiance_table` (its columns are the map's). E(n) is the map filtered by a clamped
#: cosine, so smooth: bilinear on this grid is close to it (tests/test_render_environment.py).
IRRADIANCE_ROWS = 256


def irradiance_grid(image: np.ndarray, rows: int) -> np.ndarray:
    """E(n) = ∫ L(ω) max(0, n·ω) dω (RGB, float64) of a lat-long map (H, W, 3), in its own frame, for the normals
    of a lat-long grid of `rows` rows and the map's W columns (θ_r = rπ/(rows − 1), φ_k = 2π(k + ½)/W), as
    (rows, W, 3): the sum over the map's vertices of L · max(0, n·ω) · (the solid angle of the vertex's band,
    `procedural.solid_angles`) — the map's quadrature against the clamped cosine, with an error O(h²) in the
    vertex spacing h (a constant map gives π L to 3e-5 at 256 rows). The clamped cosine between a
    vertex in row i and a normal in row r depends on their azimuths only through φ_j − φ_k, so each normal
    row is a circular correlation along the columns: one FFT per map row and per (normal row, map row) kernel."""
    img = np.asarray(image, np.float64)
    H, W = img.shape[:2]
    t = np.arange(H) * np.pi / (H - 1)
    from brdffit.render import procedural

    band = procedural.solid_angles(H)[:, 0] * (2 * H / W)  # per vertex of a row of W columns
    spec = np.fft.rfft(img * band[:, None, None], axis=1)  # (H, W//2 + 1, 3)
    dphi = 2.0 * np.pi * np.arange(W) / W
    out = np.empty((rows, W, 3))
    for r, tn in enumerate(np.arange(rows) * np.pi / (rows - 1)):
        kernel = np.maximum(np.cos(tn) * np.cos(t)[:, None] + np.sin(tn) * np.sin(t)[:, None] * np.cos(dphi), 0.0)
        # E[k] = Σ_i Σ_j Lw[i, j] K_i[j − k]: a correlation, conj of the (real, even) kernel's spectrum
        acc = np.einsum("ifc,if->fc", spec, np.conj(np.fft.rfft(kernel, axis=1)))
        out[r] = np.fft.irfft(acc, n=W, axis=0)
    return out


def _build_tables(img: np.ndarray) -> tuple:
    H, W = img.shape[:2]
    padded = np.concatenate([img, img[:, :1]], axis=1)  # the periodic column (as Mitsuba pads its bitmap)
    lum = np.asarray(padded, np.float64) @ LUMA
    cell = 0.25 * (lum[:-1, :-1] + lum[:-1, 1:] + lum[1:, :-1] + lum[1:, 1:])  # (H − 1, W)
    cos_t = np.cos(np.arange(H) * np.pi / (H - 1))
    omega = (2.0 * np.pi / W) * (cos_t[:-1] - cos_t[1:])  # solid angle of a cell in each row band
    w = cell * omega[:, None]  # (H − 1, W): ∝ the probability of each cell
    total = w.sum()
    p = w / total if total > 0 else np.full(w.shape, 1.0 / w.size)
    row_p = p.sum(1)
    rows = np.cumsum(row_p)
    rows /= rows[-1]
    cond = np.cumsum(np.where(row_p[:, None] > 0, p / np.maximum(row_p[:, None], 1e-300), 1.0 / W), axis=1)
    cond /= cond[:, -1:]
    dens = (p / omega[:, None]).ravel()
    as_j = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    return as_j(padded.reshape(-1, 3)), as_j(dens), as_j(rows), as_j(cond.ravel())


def _count_le(table, start, n: int, u):
    """The number of entries ≤ u among table[start : start + n] (ascending): a branchless binary search (one
    gather per halving, elementwise under vmap), clipped to n − 1. The halvings are a `fori_loop`, so that u
    and start are materialised once: unrolled, XLA fuses each halving's gather with a fresh copy of the
    computation of u (a sample number's whole hash chain, measured: a third of a render's time)."""
    steps = max(n, 1).bit_length()

    def halve(k, pos):
        probe = pos + jnp.left_shift(1, steps - 1 - k)
        ok = (probe <= n) & (table.at[start + jnp.minimum(probe, n) - 1].get(mode="promise_in_bounds") <= u)
        return jnp.where(ok, probe, pos)

    pos = jax.lax.fori_loop(0, steps, halve, jnp.zeros(jnp.broadcast_shapes(jnp.shape(start), jnp.shape(u)), jnp.int32))
    return jnp.minimum(pos, n - 1)


# ---------------------------------------------------------------- constructors


def directions(height: int) -> np.ndarray:
    """World directions (H, 2H, 3) of the map vertices (unrotated; `brdffit.render.procedural.directions`)."""
    from brdffit.render import procedural

    return procedural.directions(height)


def constant(radiance=1.0) -> Environment:
    """The same radiance from every direction (white furnace for radiance = 1)."""
    L = np.broadcast_to(np.asarray(radiance, np.float32), (3,))
    return Environment(np.broadcast_to(L, (2, 1, 3)).copy(), name="constant")


def from_function(fn, height: int = 256, rotation_deg: float = 0.0, name: str = "function") -> Environment:
    """Rasterise radiance fn(directions (H, 2H, 3)) -> (H, 2H, 3) into a map of `height` rows."""
    return Environment(np.asarray(fn(directions(height)), np.float32), rotation_deg, name)


def from_file(path, rotation_deg: float = 0.0, scale: float = 1.0) -> Environment:
    """A user's lat-long HDR map (`.exr` or Radiance `.hdr`, read with OpenImageIO), times `scale`, turned by
    `rotation_deg` about +y. The layout is the one above (Mitsuba's; most HDRI sites use it)."""
    from brdffit.render.image import read_hdr_image

    img = read_hdr_image(path)
    if img.shape[1] != 2 * img.shape[0]:
        raise EnvironmentMapError(
            f"{path}: a lat-long environment map is twice as wide as high (got {img.shape[1]}×{img.shape[0]})"
        )
    return Environment(np.asarray(img, np.float32) * np.float32(scale), rotation_deg, Path(path).name)


@functools.cache
def studio(height: int = 256) -> Environment:
    """The built-in studio (`brdffit.render.procedural.studio`)."""
    from brdffit.render import procedural

    return Environment(procedural.studio(height), name="studio")


@functools.cache
def sky(height: int = 256, sun_direction: tuple = SUN_DIRECTION) -> Environment:
    """The built-in clear sky around a sun in `sun_direction` (`brdffit.render.procedural.sky`; the sun disc
    itself is a directional light of the lighting preset, not part of the map)."""
    from brdffit.render import procedural

    return Environment(procedural.sky(height, tuple(sun_direction)), name="sky")


def as_jax_tables(env: Environment | None, irradiance: bool = False):
    """The traced inputs of an environment for a compiled pass ((), for none or a constant map); with
    `irradiance`, its `irradiance_table` last."""
    if env is None or not env.samples_light:
        return ()
    extra = (env.irradiance_table,) if irradiance else ()
    return jax.tree_util.tree_map(jnp.asarray, env.tables() + extra)
