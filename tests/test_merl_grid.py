"""The MERL grid geometry (brdffit.merl_grid; Matusik et al. 2003, docs/metric.md-6): bins tile the axes,
centres fall in their own bins, and the φh = 0 direction helper broadcasts."""

import jax.numpy as jnp
import numpy as np

from brdffit.geometry import half_diff_to_io
from brdffit.merl_grid import (
    N_BINS,
    N_PD,
    N_TD,
    N_TH,
    bin_centre_angles,
    bin_centre_directions,
    bin_index,
    bin_index_angles,
    bin_widths,
    flat_index,
    half_diff_to_io_np,
)


def test_bins_tile_the_axes():
    """Widths sum to the axis ranges (θh, θd ∈ [0, π/2), φd ∈ [0, π)) and each θh bin spans the interval
    between the squared edges ((i/90)² π/2, ((i+1)/90)² π/2), which contains its centre."""
    d_h, d_d, d_p = bin_widths()
    np.testing.assert_allclose([d_h.sum(), d_d.sum(), d_p.sum()], [np.pi / 2, np.pi / 2, np.pi], rtol=1e-14)
    edges = (np.arange(N_TH + 1) / N_TH) ** 2 * (np.pi / 2)
    np.testing.assert_allclose(np.diff(edges), d_h, rtol=1e-12)
    theta_h, theta_d, phi_d = bin_centre_angles()
    assert np.all((edges[:-1] < theta_h) & (theta_h < edges[1:]))
    assert theta_d.shape == (N_TD,) and phi_d.shape == (N_PD,)


def test_every_bin_centre_is_in_its_own_bin():
    """bin_index_angles inverts the centre formulas on all 90·90·180 centres, numpy and jax alike."""
    th, td, pd = np.meshgrid(*bin_centre_angles(), indexing="ij")
    ih, jd, kp = np.meshgrid(np.arange(N_TH), np.arange(N_TD), np.arange(N_PD), indexing="ij")
    want = flat_index(ih, jd, kp)
    assert np.array_equal(bin_index_angles(th, td, pd), want)
    assert np.array_equal(np.asarray(bin_index_angles(jnp.asarray(th), jnp.asarray(td), jnp.asarray(pd))), want)
    assert np.array_equal(np.sort(want.ravel()), np.arange(N_BINS))


def test_bin_centre_directions_are_the_half_diff_inverse():
    """The directions of bin centres (φh = 0) match `geometry.half_diff_to_io` and map back to their bins."""
    wi, wo = bin_centre_directions()
    assert wi.shape == wo.shape == (N_BINS, 3)
    th, td, pd = (a.ravel() for a in np.meshgrid(*bin_centre_angles(), indexing="ij"))
    sel = np.arange(0, N_BINS, 997)
    a, b = half_diff_to_io(jnp.asarray(th[sel]), 0.0, jnp.asarray(td[sel]), jnp.asarray(pd[sel]))
    np.testing.assert_allclose(wi[sel], np.asarray(a), atol=1e-14)
    np.testing.assert_allclose(wo[sel], np.asarray(b), atol=1e-14)
    assert np.array_equal(np.asarray(bin_index(jnp.asarray(wi[sel]), jnp.asarray(wo[sel]))), sel)


def test_half_diff_to_io_np_broadcasts_like_the_flat_call():
    theta_h, theta_d, phi_d = (a[::7] for a in bin_centre_angles())
    wi, wo = half_diff_to_io_np(theta_h[:, None, None], theta_d[None, :, None], phi_d[None, None, :])
    th, td, pd = np.meshgrid(theta_h, theta_d, phi_d, indexing="ij")
    fi, fo = half_diff_to_io_np(th.ravel(), td.ravel(), pd.ravel())
    assert wi.shape == wo.shape == (*th.shape, 3)
    assert np.array_equal(wi.reshape(-1, 3), fi) and np.array_equal(wo.reshape(-1, 3), fo)
