"""The MERL half/difference-angle grid (Matusik, Pfister, Brand, McMillan 2003), in one place: bin counts,
bin-centre angles and widths, the flat index, the bin of given angles or directions, and the directions of
bin centres. Used by the `.binary` reader (`brdffit.data.merl`), the measurement set (`brdffit.measure`)
and the synthetic bank's per-bin noise; it reads no file.

Axes (docs/metric.md, docs/formats.md), in Rusinkiewicz 1998 coordinates with φh dropped (isotropy):
- θh: 90 bins, non-linear — bin i covers sqrt(θh/(π/2))·90 ∈ [i, i+1) (finer near the specular peak), centre
  θh_i = ((i + ½)/90)² · π/2, width Δθh_i = ((i+1)² − i²)/90² · π/2;
- θd: 90 bins, bin j covers θd/(π/2)·90 ∈ [j, j+1), centre (j + ½)/90 · π/2, width π/180;
- φd: 180 bins over [0, π) — φd is folded into [0, π) by reciprocity (swapping wi and wo adds π to φd) —
  bin k covers φd/π·180 ∈ [k, k+1), centre (k + ½)/180 · π, width π/180.
Flat index (θh slowest, φd fastest): `kp + 180·(jd + 90·ih)`. Lookups clamp indices into range.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.geometry import io_to_half_diff

N_TH, N_TD, N_PD = 90, 90, 180
DIMS = (N_TH, N_TD, N_PD)
N_BINS = N_TH * N_TD * N_PD


def bin_centre_angles():
    """Bin-centre angles of the three axes (numpy float64): θh (90,), θd (90,), φd (180,)."""
    i = np.arange(N_TH)
    theta_h = ((i + 0.5) / N_TH) ** 2 * (np.pi / 2)
    theta_d = (np.arange(N_TD) + 0.5) / N_TD * (np.pi / 2)
    phi_d = (np.arange(N_PD) + 0.5) / N_PD * np.pi
    return theta_h, theta_d, phi_d


def bin_widths():
    """Bin widths of the three axes (numpy float64): Δθh (90,) = ((i+1)² − i²)/90² · π/2, Δθd (90,) = π/180,
    Δφd (180,) = π/180."""
    i = np.arange(N_TH)
    d_theta_h = ((i + 1) ** 2 - i**2) / N_TH**2 * (np.pi / 2)
    return d_theta_h, np.full(N_TD, np.pi / 180), np.full(N_PD, np.pi / 180)


def flat_index(ih, jd, kp):
    """Flat MERL index of bin (θh bin, θd bin, φd bin): kp + 180·(jd + 90·ih)."""
    return kp + N_PD * (jd + N_TD * ih)


def _bins_from_angles(theta_h, theta_d, phi_d):
    """(θh bin, θd bin, φd bin) int64 of angles (numpy, or jax if any input is a jax array): the inverse of
    the bin-centre formulas, φd folded into [0, π), clamped into range."""
    xp = jnp if any(isinstance(a, jax.Array) for a in (theta_h, theta_d, phi_d)) else np
    ih = xp.floor(xp.sqrt(xp.clip(theta_h, 0.0, None) / (np.pi / 2)) * N_TH)
    jd = xp.floor(theta_d / (np.pi / 2) * N_TD)
    kp = xp.floor(xp.mod(phi_d, np.pi) / np.pi * N_PD)  # mod π: the reciprocity fold into [0, π)
    ih = xp.clip(ih, 0, N_TH - 1).astype(xp.int64)
    jd = xp.clip(jd, 0, N_TD - 1).astype(xp.int64)
    kp = xp.clip(kp, 0, N_PD - 1).astype(xp.int64)
    return ih, jd, kp


def bin_index_angles(theta_h, theta_d, phi_d):
    """Flat MERL bin index (int64) of half/difference angles (φd folded, clamped); numpy or jax."""
    return flat_index(*_bins_from_angles(theta_h, theta_d, phi_d))


@jax.jit
def bin_index(wi, wo):
    """Flat MERL bin index (int64, shape (...)) of direction pairs (..., 3), via Rusinkiewicz coordinates
    (`brdffit.geometry.io_to_half_diff`)."""
    theta_h, _, theta_d, phi_d = io_to_half_diff(wi, wo)
    return bin_index_angles(theta_h, theta_d, phi_d)


def half_diff_to_io_np(theta_h, theta_d, phi_d):
    """`geometry.half_diff_to_io` at φh = 0, in numpy for building large grids fast (tested against it):
    wi = R_y(θh) d(θd, φd), wo = 2 (wi·h) h − wi with wi·h = cos θd (Rusinkiewicz 1998 §3).

    The angles broadcast against each other (e.g. (90, 1, 1), (1, 90, 1), (1, 1, 180) for the whole grid);
    wi and wo have the broadcast shape + (3,)."""
    st, ct = np.sin(theta_h), np.cos(theta_h)
    dx, dy, dz = np.sin(theta_d) * np.cos(phi_d), np.sin(theta_d) * np.sin(phi_d), np.cos(theta_d)
    wi = np.stack(np.broadcast_arrays(ct * dx + st * dz, dy, -st * dx + ct * dz), axis=-1)
    h = np.stack(np.broadcast_arrays(st, np.zeros_like(st), ct), axis=-1)
    wo = 2.0 * dz[..., None] * h - wi
    return wi, wo


def bin_centre_directions():
    """(wi, wo), each (90·90·180, 3) float64, of every bin centre at φh = 0, in flat MERL order."""
    th, td, pd = (a.ravel() for a in np.meshgrid(*bin_centre_angles(), indexing="ij"))
    return half_diff_to_io_np(th, td, pd)
