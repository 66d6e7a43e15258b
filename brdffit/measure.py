"""Measurement sets: the MERL bin centres a model is compared on, with their measure weights (docs/metric.md).

The standard set is the MERL grid (Matusik et al. 2003; its geometry: `brdffit.merl_grid`) at bin centres, φh = 0,
θh_i = ((i + ½)/90)² · π/2, θd_j = (j + ½)/90 · π/2, φd_k = (k + ½)/180 · π, keeping bins with θi < 80° and
θo < 80°. A bin's weight is its measure in (ωi, ωo) space up to constants,
w = sin θh · Δθh_i · sin θd · cos θd · Δθd · Δφd (dωi dωo = 4 cos θd dωh dωd), so that
Σw · 16π ≈ (2π(1 − cos 80°))² (φh contributes 2π and φd ∈ [0, 2π) twice the half range by reciprocity).

Coarse subsets (`stride` > 1) take one bin centre per group of s consecutive bins along each axis (the bin at
the middle of the group, rounded down), weight it by the product of its groups' summed per-axis factors, and
rescale all weights by one factor so that Σw is the standard set's total (the subset's own sum is off by a
few % near the 80° cut: +4.1% at stride 2; every metric is a ratio of weighted sums, so it is unaffected).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.merl_grid import N_PD, N_TD, N_TH, bin_centre_angles, bin_widths, flat_index, half_diff_to_io_np
from brdffit.precision import x64_enabled

Array = jax.Array


class MeasurementSet(NamedTuple):
    """N measured configurations (a JAX pytree), float64, in flat MERL order (θh slowest, φd fastest)."""

    wi: Array  # (N, 3) toward the light
    wo: Array  # (N, 3) toward the viewer
    weight: Array  # (N,) measure weights, docs/metric.md (subsets: scaled so Σw keeps the full-set total)
    cos_i: Array  # (N,) = wi[:, 2]
    theta_h: Array  # (N,) bin-centre angles
    theta_d: Array
    phi_d: Array
    index: Array  # (N,) int64 flat MERL index phi_d + 180·(theta_d + 90·theta_h)
    phi_h: Array | None = None  # (N,) on an anisotropic (4-D) set (brdffit.measure_aniso); None: φh = 0, isotropic

    @property
    def size(self) -> int:
        return int(self.weight.shape[0])


def _strides(stride) -> tuple[int, int, int]:
    s = (stride,) * 3 if np.ndim(stride) == 0 else tuple(stride)
    if len(s) != 3 or not all(int(x) == x and x >= 1 for x in s):
        raise ValueError(f"stride must be a positive int or three of them (s_h, s_d, s_phi), got {stride!r}")
    return tuple(int(x) for x in s)


def _groups(n: int, s: int):
    """Group starts along one axis (groups of s consecutive bins) and the picked bin of each group (its
    middle, rounded down)."""
    starts = np.arange(0, n, s)
    sizes = np.minimum(starts + s, n) - starts
    return starts, starts + (sizes - 1) // 2


def axis_weights():
    """Separable per-axis weight factors of the full grid (numpy): θh (90,), θd (90,), φd (180,)."""
    theta_h, theta_d, _ = bin_centre_angles()
    d_theta_h, d_theta_d, d_phi_d = bin_widths()
    return np.sin(theta_h) * d_theta_h, np.sin(theta_d) * np.cos(theta_d) * d_theta_d, d_phi_d


def _in_cut(theta_h, theta_d, phi_d, cos_max):
    """cos θi > cos_max and cos θo > cos_max at bin centres (broadcasting angles, φh = 0)."""
    wi, wo = half_diff_to_io_np(theta_h, theta_d, phi_d)
    return (wi[..., 2] > cos_max) & (wo[..., 2] > cos_max)


@functools.lru_cache(maxsize=16)
def _build(strides: tuple[int, int, int], max_theta_deg: float, x64: bool) -> MeasurementSet:
    del x64  # a cache key only: the arrays take JAX's float width at the time they are built
    theta_h, theta_d, phi_d = bin_centre_angles()
    w_h, w_d, w_p = axis_weights()
    c = np.cos(np.deg2rad(max_theta_deg))
    groups = [_groups(n, s) for n, s in zip((N_TH, N_TD, N_PD), strides, strict=True)]
    # per axis: the picked bins and the summed weight factor of their groups (= the bin's own at stride 1)
    (ih, wh), (jd, wd), (kp, wp) = (
        (picked, np.add.reduceat(w, starts))
        for (starts, picked), w in zip(groups, (w_h, w_d, w_p), strict=True)
    )
    keep = _in_cut(theta_h[ih, None, None], theta_d[None, jd, None], phi_d[None, None, kp], c)
    I, J, K = (a[keep] for a in np.meshgrid(ih, jd, kp, indexing="ij"))
    W = (wh[:, None, None] * wd[None, :, None] * wp[None, None, :])[keep]
    if strides != (1, 1, 1):  # rescale so Σw is the standard set's total (a metric's ratio is unchanged)
        full = (w_h[:, None, None] * w_d[None, :, None] * w_p[None, None, :])[
            _in_cut(theta_h[:, None, None], theta_d[None, :, None], phi_d[None, None, :], c)
        ]
        W = W * (full.sum() / W.sum())
    th, td, pd = theta_h[I], theta_d[J], phi_d[K]
    wi, wo = half_diff_to_io_np(th, td, pd)
    return from_arrays(wi, wo, W, th, td, pd, flat_index(I, J, K))


def from_arrays(wi, wo, weight, theta_h, theta_d, phi_d, index, phi_h=None) -> MeasurementSet:
    """A `MeasurementSet` from numpy arrays (cos θi taken from wi; `phi_h` only on a 4-D set)."""
    wi = np.asarray(wi)
    return MeasurementSet(
        wi=jnp.asarray(wi),
        wo=jnp.asarray(wo),
        weight=jnp.asarray(weight),
        cos_i=jnp.asarray(wi[:, 2]),
        theta_h=jnp.asarray(theta_h),
        theta_d=jnp.asarray(theta_d),
        phi_d=jnp.asarray(phi_d),
        index=jnp.asarray(np.asarray(index).astype(np.int64)),
        phi_h=None if phi_h is None else jnp.asarray(phi_h),
    )


def measurement_set(stride=1, max_theta_deg: float = 80.0) -> MeasurementSet:
    """The MERL bin centres with θi, θo < max_theta_deg (docs/metric.md); `stride` an int or (s_h, s_d, s_phi)
    takes one bin per group of s bins along each axis (quick subsets). Cached per arguments."""
    return _build(_strides(stride), float(max_theta_deg), x64_enabled())


def standard_set() -> MeasurementSet:
    """The standard measurement set of docs/metric.md (= `measurement_set(1)`)."""
    return measurement_set(1)


def solid_angle_product(max_theta_deg: float = 80.0) -> float:
    """(2π(1 − cos θmax))²: the (ωi, ωo) measure of the set's domain, which Σw · 16π approximates."""
    return (2 * np.pi * (1 - np.cos(np.deg2rad(max_theta_deg)))) ** 2
