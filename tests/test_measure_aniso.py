"""Anisotropic (4-D) measurement sets (brdffit.measure_aniso): the measure, the cut, the coordinates, and that an
isotropic BRDF's errors on them agree with the isotropic standard set's."""

import jax.numpy as jnp
import numpy as np
import pytest

import brdffit  # noqa: F401  (enables float64)
from brdffit import metrics
from brdffit.geometry import io_to_half_diff
from brdffit.measure import solid_angle_product, standard_set
from brdffit.measure_aniso import RESOLUTIONS, anisotropic_set
from brdffit.merl_grid import bin_index
from brdffit.models import get_model


@pytest.mark.parametrize("resolution", list(RESOLUTIONS))
def test_weights_are_the_measure_of_the_domain(resolution):
    """16 Σw = (2π(1 − cos 80°))², the (ωi, ωo) measure of θi, θo < 80° (docs/metric.md), within 0.1%
    (measured: 2.0e-4 coarse, 7.2e-5 standard); every point is inside the cut."""
    s = anisotropic_set(resolution)
    assert abs(16.0 * float(jnp.sum(s.weight)) / solid_angle_product() - 1.0) < 1e-3
    assert float(jnp.min(s.wi[:, 2])) > np.cos(np.radians(80.0))
    assert float(jnp.min(s.wo[:, 2])) > np.cos(np.radians(80.0))
    assert np.all(np.asarray(s.weight) > 0)
    n_th, n_ph, n_td, n_pd = RESOLUTIONS[resolution]
    assert s.size % n_ph == 0 and s.size < n_th * n_ph * n_td * n_pd


def test_coordinates_round_trip_and_merl_index():
    s = anisotropic_set("coarse")
    th, ph, td, pd = io_to_half_diff(s.wi, s.wo)
    np.testing.assert_allclose(np.asarray(th), np.asarray(s.theta_h), atol=1e-12)
    np.testing.assert_allclose(np.asarray(td), np.asarray(s.theta_d), atol=1e-12)
    tilted = np.asarray(s.theta_h) > 1e-6  # φh is undefined at θh = 0
    np.testing.assert_allclose(np.mod(np.asarray(ph), 2 * np.pi)[tilted], np.asarray(s.phi_h)[tilted], atol=1e-9)
    np.testing.assert_allclose(np.cos(np.asarray(pd)), np.cos(np.asarray(s.phi_d)), atol=1e-9)
    assert np.all(np.asarray(bin_index(s.wi, s.wo)) == np.asarray(s.index))
    assert np.all(np.asarray(s.phi_h) >= 0) and np.all(np.asarray(s.phi_h) < np.pi)


@pytest.mark.parametrize("a,b", [("ggx", 0.2), ("beckmann", 0.4)])
def test_isotropic_errors_agree_with_the_isotropic_set(a, b):
    """For isotropic BRDFs both sets approximate the same integral: the Ngan and E2 errors between two fits
    agree within 1% (measured 0.23% and 0.00% Ngan; the 4-D standard set is coarser in θh, θd, φd than MERL's grid)."""
    model = get_model(a)
    p1 = model.params_from({"kd": [0.1, 0.2, 0.3], "ks": [0.5, 0.4, 0.3], "alpha": b, "f0": 0.6})
    p2 = model.params_from({"kd": [0.12, 0.2, 0.25], "ks": [0.45, 0.4, 0.35], "alpha": b * 1.15, "f0": 0.6})
    for s_iso, s_4d in ((standard_set(), anisotropic_set("standard")),):
        for metric in (metrics.ngan_error, metrics.low_e2):
            e_iso = float(metric(model.eval(p1, s_iso.wi, s_iso.wo), model.eval(p2, s_iso.wi, s_iso.wo), s_iso))
            e_4d = float(metric(model.eval(p1, s_4d.wi, s_4d.wo), model.eval(p2, s_4d.wi, s_4d.wo), s_4d))
            assert abs(e_4d / e_iso - 1.0) < 0.01, (metric.__name__, e_iso, e_4d)


def test_bad_resolution_is_refused():
    with pytest.raises(ValueError, match="resolution"):
        anisotropic_set((4, 4, 4))
    with pytest.raises(KeyError):
        anisotropic_set("fine")
