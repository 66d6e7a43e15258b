"""Measurement sets and their weights (docs/metric.md), and the error metrics (Ngan 2005, Löw 2012 E2)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.geometry import half_diff_to_io
from brdffit.measure import (
    MeasurementSet,
    _build,
    axis_weights,
    measurement_set,
    solid_angle_product,
    standard_set,
)
from brdffit.merl_grid import flat_index, half_diff_to_io_np
from brdffit.metrics import METRICS, low_e2, ngan_error, relative_l2, valid_mask

TOTAL = (2 * np.pi * (1 - np.cos(np.deg2rad(80.0)))) ** 2  # the (ωi, ωo) measure of θi, θo < 80°


# ------------------------------------------------------------------------------------------ measurement sets
def test_standard_set_size_weights_and_fields():
    m = standard_set()
    assert m is measurement_set(1) is measurement_set((1, 1, 1))  # cached
    assert m.size == 909_696
    assert solid_angle_product() == pytest.approx(TOTAL, rel=1e-15)
    assert float(m.weight.sum()) * 16 * np.pi == pytest.approx(TOTAL, rel=1e-3)
    assert m.wi.dtype == m.weight.dtype == jnp.float64 and m.index.dtype == jnp.int64
    c80 = np.cos(np.deg2rad(80.0))
    assert float(m.wi[:, 2].min()) > c80 and float(m.wo[:, 2].min()) > c80
    assert np.array_equal(np.asarray(m.cos_i), np.asarray(m.wi[:, 2]))
    np.testing.assert_allclose(np.linalg.norm(np.asarray(m.wo), axis=1), 1.0, atol=1e-14)
    assert np.all(np.diff(np.asarray(m.index)) > 0)  # flat MERL order, each bin once

    # one hand-checked bin: (i, j, k) = (10, 20, 30)
    sel = int(np.flatnonzero(np.asarray(m.index) == flat_index(10, 20, 30))[0])
    th, td, pd = (10.5 / 90) ** 2 * np.pi / 2, 20.5 / 90 * np.pi / 2, 30.5 / 180 * np.pi
    assert (float(m.theta_h[sel]), float(m.theta_d[sel]), float(m.phi_d[sel])) == pytest.approx((th, td, pd))
    w = (
        math.sin(th)
        * (11**2 - 10**2)
        / 90**2
        * (np.pi / 2)
        * math.sin(td)
        * math.cos(td)
        * (np.pi / 180) ** 2
    )
    assert float(m.weight[sel]) == pytest.approx(w, rel=1e-12)


def test_directions_match_geometry():
    m = measurement_set(4)
    wi, wo = half_diff_to_io(m.theta_h, jnp.zeros_like(m.theta_h), m.theta_d, m.phi_d)
    np.testing.assert_allclose(np.asarray(m.wi), np.asarray(wi), atol=1e-15)
    np.testing.assert_allclose(np.asarray(m.wo), np.asarray(wo), atol=1e-15)
    a, b = half_diff_to_io_np(np.asarray(m.theta_h), np.asarray(m.theta_d), np.asarray(m.phi_d))
    assert np.array_equal(a, np.asarray(m.wi)) and np.array_equal(b, np.asarray(m.wo))


@pytest.mark.parametrize("stride", [2, 3, (1, 1, 4), (2, 3, 5)])
def test_subsets_keep_the_total_and_take_every_sth_bin(stride):
    m, full = measurement_set(stride), standard_set()
    s = (stride,) * 3 if isinstance(stride, int) else stride
    assert float(m.weight.sum()) * 16 * np.pi == pytest.approx(TOTAL, rel=0.03)
    assert m.size == pytest.approx(full.size / np.prod(s), rel=0.1)
    idx = np.asarray(m.index)
    i, j, k = idx // (90 * 180), (idx // 180) % 90, idx % 180
    assert np.all(i % s[0] == (s[0] - 1) // 2) and np.all(j % s[1] == (s[1] - 1) // 2)
    assert np.all(k % s[2] == (s[2] - 1) // 2)
    assert np.all(np.isin(idx, np.asarray(full.index)))  # a subset of the standard set's bins


def test_stride_two_weights_before_rescaling():
    # a picked bin weighs its groups' summed per-axis factors; that sum alone is within a few % of the total
    # (the 80° cut is applied at the picked centres), then one factor rescales it to the standard set's total
    m = measurement_set(2)
    assert m.size == 115_495
    w_h, w_d, w_p = axis_weights()
    g_h, g_d, g_p = w_h.reshape(45, 2).sum(1), w_d.reshape(45, 2).sum(1), w_p.reshape(90, 2).sum(1)
    idx = np.asarray(m.index)
    i, j, k = idx // (90 * 180), (idx // 180) % 90, idx % 180
    raw = g_h[i // 2] * g_d[j // 2] * g_p[k // 2]
    assert raw.sum() * 16 * np.pi == pytest.approx(TOTAL, rel=0.05)
    ratio = np.asarray(m.weight) / raw
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)


def test_build_is_cached_and_reproducible():
    """(Its speed is a benchmark's business, not a test's: no wall-clock threshold on a shared machine.)"""
    _build.cache_clear()
    first = measurement_set(1)
    assert measurement_set(1) is first and _build.cache_info().hits >= 1  # built once per stride
    _build.cache_clear()
    again = measurement_set(1)
    assert again is not first
    for field in ("index", "weight", "wi", "wo"):
        np.testing.assert_array_equal(np.asarray(getattr(again, field)), np.asarray(getattr(first, field)))


def test_bad_stride():
    for bad in (0, -1, 1.5, (1, 2)):
        with pytest.raises(ValueError, match="stride"):
            measurement_set(bad)


# ------------------------------------------------------------------------------------------------- metrics
def tiny_set():
    """Three hand-made bins: weights 1, 2, 3 and cos θi 1, 0.5, 0.8."""
    cos_i = jnp.array([1.0, 0.5, 0.8])
    wi = jnp.stack([jnp.sqrt(1 - cos_i**2), jnp.zeros(3), cos_i], axis=-1)
    z = jnp.zeros(3)
    return MeasurementSet(wi, wi, jnp.array([1.0, 2.0, 3.0]), cos_i, z, z, z, jnp.arange(3))


F_MODEL = jnp.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [2.0, 2.0, 2.0]])
F_DATA = jnp.array([[1.0, 1.0, 1.0], [1.0, 2.0, 3.0], [1.0, 1.0, 1.0]])


def test_ngan_error_by_hand():
    m = tiny_set()
    # bin 1: c=1, diffs (0, 1, 2) -> 5, w 1 -> 5; bin 2: c=.5, diffs (1, 2, 3)/2 -> 3.5, w 2 -> 7;
    # bin 3: c=.8, diffs (1, 1, 1)·.8 -> 1.92, w 3 -> 5.76; E = sqrt(17.76 / (3·6))
    assert float(ngan_error(F_MODEL, F_DATA, m)) == pytest.approx(math.sqrt(17.76 / 18), rel=1e-14)
    assert float(ngan_error(F_DATA, F_DATA, m)) == 0.0
    assert METRICS["ngan"] is ngan_error


def test_invalid_bins_are_dropped():
    m = tiny_set()
    nan = F_DATA.at[2, 1].set(jnp.nan)  # bin 3 invalid: E = sqrt((5 + 7) / (3·3))
    assert float(ngan_error(F_MODEL, nan, m)) == pytest.approx(math.sqrt(12 / 9), rel=1e-14)
    neg = F_DATA.at[1, 0].set(-1.0)  # bin 2 invalid (MERL's negative mark): sqrt((5 + 5.76) / (3·4))
    assert float(ngan_error(F_MODEL, neg, m)) == pytest.approx(math.sqrt(10.76 / 12), rel=1e-14)
    inf = F_DATA.at[0, 2].set(jnp.inf)
    assert float(ngan_error(F_MODEL, inf, m)) == pytest.approx(math.sqrt(12.76 / 15), rel=1e-14)
    assert np.array_equal(np.asarray(valid_mask(nan)), [True, True, False])
    assert np.array_equal(np.asarray(valid_mask(neg)), [True, False, True])
    assert bool(valid_mask(jnp.zeros((1, 3)))[0])  # zero is a valid value
    for metric in METRICS.values():
        assert np.isnan(float(metric(F_MODEL, jnp.full((3, 3), jnp.nan), m)))  # nothing valid -> NaN
        assert np.isfinite(float(metric(F_MODEL, nan, m)))
    # the gradient ignores dropped bins too (no NaN leaks through jnp.where)
    g = jax.grad(lambda f: ngan_error(f, nan, m))(F_MODEL)
    assert np.all(np.isfinite(np.asarray(g))) and np.all(np.asarray(g)[2] == 0)


def test_low_e2_and_relative_l2_by_hand():
    m = tiny_set()
    w, c = [1.0, 2.0, 3.0], [1.0, 0.5, 0.8]
    num = sum(
        w[b]
        * sum(
            (math.log(1 + c[b] * float(F_MODEL[b, k])) - math.log(1 + c[b] * float(F_DATA[b, k]))) ** 2
            for k in range(3)
        )
        for b in range(3)
    )
    assert float(low_e2(F_MODEL, F_DATA, m)) == pytest.approx(math.sqrt(num / 18), rel=1e-13)
    # ‖c (f_m − f_d)‖² = 17.76; ‖c f_d‖² = 1·3 + 2·(.25·14) + 3·(.64·3) = 15.76
    assert float(relative_l2(F_MODEL, F_DATA, m)) == pytest.approx(math.sqrt(17.76 / 15.76), rel=1e-14)
    for metric in (low_e2, relative_l2):
        assert float(metric(F_DATA, F_DATA, m)) == 0.0
    assert set(METRICS) == {"ngan", "low-e2", "relative-l2"}


def test_metrics_on_the_standard_set():
    m = measurement_set(3)
    f = jnp.broadcast_to(jnp.array([0.1, 0.2, 0.3]), (m.size, 3))
    # a constant offset δ in every channel: E = δ·sqrt(Σ w cos² / Σ w)
    e = float(ngan_error(f + 0.01, f, m))
    ref = 0.01 * math.sqrt(float(jnp.sum(m.weight * m.cos_i**2) / jnp.sum(m.weight)))
    assert e == pytest.approx(ref, rel=1e-12)
    assert float(jax.jit(ngan_error)(f + 0.01, f, m)) == pytest.approx(e, rel=1e-14)
