"""Anisotropic measurement sets: bins over all four Rusinkiewicz angles (θh, φh, θd, φd), with the θ < 80° cut
and measure weights of the isotropic set generalised (docs/metric.md, "Anisotropic measurement sets").

Grid. θh has `n_th` bins with MERL's squared spacing (bin i covers √(θh/(π/2))·n_th ∈ [i, i + 1), finer near
the specular peak), θd `n_td` uniform bins over [0, π/2), φd `n_pd` uniform bins over [0, π) (reciprocity:
swapping wi and wo adds π to φd), φh `n_ph` uniform bins over [0, π): every anisotropic model here is
invariant under the rotation by π about the normal (D depends on m_x², m_y², Λ on ω_x², ω_y²), which adds π to
φh and leaves (θh, θd, φd).

Weights. dωi dωo = 4 cos θd dωh dωd (Rusinkiewicz 1998; the isotropic derivation, docs/metric.md), so a bin's
measure is ∫ sin θh dθh dφh · sin θd cos θd dθd dφd up to the constant 4; the two half ranges (φh, φd) make
16 Σw the (ωi, ωo) measure of the domain, (2π(1 − cos 80°))² (`measure.solid_angle_product`). The cut
θi, θo < 80° does not depend on φh (a rotation about the normal keeps polar angles), so it is decided on the
(θh, θd, φd) grid. At the coarse resolutions here the isotropic set's midpoint rule (a bin is in or out by its
centre) errs by ~0.2% near the cut, so a bin the cut crosses is integrated on a 4×4×4 sub-grid: its weight is
the measure of its part inside the cut and its sample point that part's centroid (in angle coordinates), which
lies inside the cut; every cell's measure is the exact integral (Δ(−cos θh) · Δ(sin²θd)/2 · Δφd · Δφh; a cut
cell's times its inside fraction). Σw then matches the domain's measure to ~1e-4 (tests/test_measure_aniso.py).

`index` holds each bin's flat MERL index (`merl_grid.bin_index`), so tabulated isotropic data (MERL) and the
synthetic bank's per-bin noise look values up as on the isotropic sets.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np

from brdffit.geometry import half_diff_to_io
from brdffit.measure import MeasurementSet, from_arrays
from brdffit.merl_grid import bin_index_angles
from brdffit.precision import x64_enabled

#: (n_th, n_ph, n_td, n_pd) of the named resolutions: "standard" ≈ 1.0M bins (the isotropic standard set's
#: size), "coarse" ≈ 66k (the start grid and first LM runs, quick looks)
RESOLUTIONS = {"standard": (32, 24, 32, 64), "coarse": (16, 12, 16, 32)}
SUB = 4  # sub-grid per axis of a bin the 80° cut crosses


def _edges_theta_h(n):
    return (np.arange(n + 1) / n) ** 2 * (np.pi / 2)


def _cell_grid(edges_h, edges_d, edges_p, sub):
    """Sub-cell centres and measures of every (θh, θd, φd) cell: arrays (Nh, Nd, Np, sub³)."""
    def split(e):  # sub-intervals of each cell: centres (n, sub) and widths (n, sub)
        t = (np.arange(sub) + 0.5) / sub
        lo, w = e[:-1, None], np.diff(e)[:, None]
        return lo + w * t, np.broadcast_to(w / sub, (len(e) - 1, sub))

    (ch, wh), (cd, wd), (cp, wp) = split(edges_h), split(edges_d), split(edges_p)
    mh, md, mp = np.sin(ch) * wh, np.sin(cd) * np.cos(cd) * wd, wp
    shape = (len(ch), len(cd), len(cp), sub, sub, sub)
    th = np.broadcast_to(ch[:, None, None, :, None, None], shape)
    td = np.broadcast_to(cd[None, :, None, None, :, None], shape)
    pd = np.broadcast_to(cp[None, None, :, None, None, :], shape)
    mu = mh[:, None, None, :, None, None] * md[None, :, None, None, :, None] * mp[None, None, :, None, None, :]
    flat = shape[:3] + (sub**3,)
    return th.reshape(flat), td.reshape(flat), pd.reshape(flat), mu.reshape(flat)


def _inside(theta_h, theta_d, phi_d, cos_max):
    """cos θi > cos_max and cos θo > cos_max (φh = 0; the cut does not depend on φh)."""
    st, ct = np.sin(theta_h), np.cos(theta_h)
    dx, dz = np.sin(theta_d) * np.cos(phi_d), np.cos(theta_d)
    zi = -st * dx + ct * dz
    zo = 2.0 * dz * ct - zi
    return (zi > cos_max) & (zo > cos_max)


@functools.lru_cache(maxsize=8)
def _build(dims: tuple[int, int, int, int], max_theta_deg: float, x64: bool) -> MeasurementSet:
    del x64  # a cache key only (the arrays take JAX's float width when built)
    n_th, n_ph, n_td, n_pd = dims
    c = np.cos(np.deg2rad(max_theta_deg))
    e_h, e_d, e_p = _edges_theta_h(n_th), np.linspace(0, np.pi / 2, n_td + 1), np.linspace(0, np.pi, n_pd + 1)
    # cells: midpoint rule where the whole cell is inside, the inside part's measure and centroid where cut
    th, td, pd, mu = _cell_grid(e_h, e_d, e_p, SUB)
    ins = _inside(th, td, pd, c)
    frac_any, frac_all = ins.any(-1), ins.all(-1)
    w_in = np.where(ins, mu, 0.0)
    m_in = w_in.sum(-1)
    safe = np.where(m_in > 0, m_in, 1.0)
    cen = [np.sum(w_in * a, -1) / safe for a in (th, td, pd)]
    # cell centres: θh at MERL's squared-spacing centre (as the isotropic set), θd and φd at the middle
    mid = [((np.arange(n_th) + 0.5) / n_th) ** 2 * (np.pi / 2)] + [0.5 * (e[1:] + e[:-1]) for e in (e_d, e_p)]
    grids = np.meshgrid(*mid, indexing="ij")
    # exact cell measures: ∫ sin θh dθh = Δ(−cos θh), ∫ sin θd cos θd dθd = Δ(sin² θd)/2
    exact = (-np.diff(np.cos(e_h)))[:, None, None] * (np.diff(np.sin(e_d) ** 2) / 2)[None, :, None] \
        * np.diff(e_p)[None, None, :]
    cell_measure = np.where(frac_all, exact, exact * m_in / mu.sum(-1))
    whole = frac_all & _inside(*grids, c)
    keep = frac_any
    pick = [np.where(whole, g, cc)[keep] for g, cc in zip(grids, cen, strict=True)]
    w3 = cell_measure[keep]
    # φh bins: the (θh, θd, φd) cells repeated, weight × Δφh
    ph_edges = np.linspace(0, np.pi, n_ph + 1)
    ph = 0.5 * (ph_edges[1:] + ph_edges[:-1])
    n3 = w3.shape[0]
    th4, td4, pd4 = (np.tile(a, n_ph) for a in pick)
    ph4 = np.repeat(ph, n3)
    w4 = np.tile(w3, n_ph) * (np.pi / n_ph)
    wi, wo = half_diff_to_io(jnp.asarray(th4), jnp.asarray(ph4), jnp.asarray(td4), jnp.asarray(pd4))
    return from_arrays(wi, wo, w4, th4, td4, pd4, bin_index_angles(th4, td4, pd4), phi_h=ph4)


def anisotropic_set(resolution: str | tuple[int, int, int, int] = "standard",
                    max_theta_deg: float = 80.0) -> MeasurementSet:
    """The 4-D measurement set at a named resolution ("standard", "coarse"; `RESOLUTIONS`) or explicit bin
    counts (n_th, n_ph, n_td, n_pd), with θi, θo < max_theta_deg. Cached per arguments."""
    dims = RESOLUTIONS[resolution] if isinstance(resolution, str) else tuple(int(x) for x in resolution)
    if len(dims) != 4 or min(dims) < 1:
        raise ValueError(f"resolution must be one of {sorted(RESOLUTIONS)} or four positive bin counts, "
                         f"got {resolution!r}")
    return _build(dims, float(max_theta_deg), x64_enabled())
