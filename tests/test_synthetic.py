"""The synthetic bank: ≥ 12 documented targets outside the fitted family, physically sane, seeded noise."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.data import synthetic
from brdffit.data.sources import load_materials
from brdffit.errors import DataError
from brdffit.measure import measurement_set
from brdffit.models import get_model

MSET = measurement_set((3, 6, 12))


def test_bank_is_large_and_documented():
    assert len(synthetic.BANK) >= 12
    classes = {t.material_class for t in synthetic.BANK}
    assert {"diffuse", "plastic", "metal", "fabric", "paint"} <= classes
    for t in synthetic.BANK:
        assert t.description and t.components
        # outside the fitted family: either a non-fitted model, or a sum of several components
        fitted = [get_model(m).fitted for m, _ in t.components]
        assert len(t.components) > 1 or not all(fitted), t.name


@pytest.mark.parametrize("name", synthetic.names())
def test_targets_are_finite_positive_reciprocal(name):
    (mat,) = load_materials(f"synthetic:{name}")
    v = np.asarray(mat.sample(MSET))
    assert v.shape == (MSET.size, 3) and np.all(np.isfinite(v)) and np.all(v >= 0) and v.max() > 0
    back = np.asarray(mat.evaluate(MSET.wo, MSET.wi))
    np.testing.assert_allclose(back, v, rtol=1e-9, atol=1e-12)
    below = np.asarray(mat.evaluate(MSET.wi * jnp.array([1.0, 1.0, -1.0]), MSET.wo))
    assert np.all(below == 0)


def test_all_loads_every_target():
    assert [m.name for m in load_materials("synthetic:all")] == synthetic.names()


def test_noise_is_seeded_multiplicative_and_unbiased():
    (clean,) = load_materials("synthetic:chalk")
    (a,) = load_materials("synthetic:chalk?noise=0.1&seed=3")
    (b,) = load_materials("synthetic:chalk?noise=0.1&seed=3")
    (c,) = load_materials("synthetic:chalk?noise=0.1&seed=4")
    va, vb, vc, v0 = (np.asarray(m.sample(MSET)) for m in (a, b, c, clean))
    np.testing.assert_array_equal(va, vb)
    assert not np.allclose(va, vc)
    ratio = va / v0
    assert np.allclose(ratio[:, 0], ratio[:, 1]) and np.all(ratio > 0)  # one factor per bin, all channels
    assert abs(np.log(ratio[:, 0]).std() - 0.1) < 0.01
    assert abs(ratio.mean() - 1.0) < 0.01
    # the same bin gets the same noise on another measurement set
    other = measurement_set((3, 6, 12), max_theta_deg=70.0)
    common, ia, ib = np.intersect1d(np.asarray(MSET.index), np.asarray(other.index), return_indices=True)
    assert common.size > 0
    np.testing.assert_allclose(va[ia], np.asarray(a.sample(other))[ib], rtol=1e-12)
    assert a.source == "synthetic:chalk?noise=0.1&seed=3"


@pytest.mark.parametrize("spec", ["synthetic:nope", "synthetic:chalk?noise=x", "synthetic:chalk?color=1",
                                  "synthetic:chalk?noise=-1"])
def test_bad_specs(spec):
    with pytest.raises(DataError):
        load_materials(spec)


# ------------------------------------------------------------------------------------- anisotropic targets


def test_anisotropic_bank_is_documented_and_outside_the_fitted_family():
    assert len(synthetic.ANISOTROPIC_BANK) >= 3
    assert not set(synthetic.anisotropic_names()) & set(synthetic.names())  # synthetic:all stays isotropic
    assert any(t.tangent_angle != 0 for t in synthetic.ANISOTROPIC_BANK)  # a rotated-tangent case
    for t in synthetic.ANISOTROPIC_BANK:
        assert t.description and t.anisotropic
        # outside every fitted model: a model that is not fitted, or two non-Lambertian lobes (a Lambert term
        # beside one lobe is the fitted models' own kd/π)
        lobes = [m for m, _ in t.components if m != "lambert"]
        assert len(lobes) > 1 or not all(get_model(m).fitted for m in lobes), t.name
    mats = load_materials("synthetic:anisotropic")
    assert [m.name for m in mats] == synthetic.anisotropic_names() and all(m.anisotropic for m in mats)
    assert not any(m.anisotropic for m in load_materials("synthetic:all"))


@pytest.mark.parametrize("name", synthetic.anisotropic_names())
def test_anisotropic_targets_are_finite_positive_reciprocal_and_depend_on_phi_h(name):
    from brdffit.geometry import half_diff_to_io

    (mat,) = load_materials(f"synthetic:{name}")
    wi, wo = np.asarray(MSET.wi), np.asarray(MSET.wo)
    v = np.asarray(mat.evaluate(wi, wo))
    assert np.all(np.isfinite(v)) and np.all(v >= 0) and v.max() > 0
    np.testing.assert_allclose(np.asarray(mat.evaluate(wo, wi)), v, rtol=1e-9, atol=1e-12)
    flip = np.array([1.0, 1.0, -1.0])
    assert np.all(np.asarray(mat.evaluate(wi * flip, wo)) == 0)
    # near the specular peak (θh 0.1, θd 0.3), turning the half vector's azimuth changes the value (by > 2×)
    th, td, pd = np.full(36, 0.1), np.full(36, 0.3), np.full(36, 1.0)
    ph = np.linspace(0, np.pi, 36, endpoint=False)
    a, b = half_diff_to_io(jnp.asarray(th), jnp.asarray(ph), jnp.asarray(td), jnp.asarray(pd))
    g = np.asarray(mat.evaluate(a, b))[:, 1]
    assert g.max() > 2.0 * g.min(), (name, g.min(), g.max())


def test_the_rotated_target_is_its_components_in_the_rotated_frame():
    (mat,) = load_materials("synthetic:brushed-steel-rotated")
    recipe = synthetic.RECIPES["brushed-steel-rotated"]
    c, s = np.cos(recipe.tangent_angle), np.sin(recipe.tangent_angle)
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> tangent frame (rotation by −angle)
    wi, wo = np.asarray(MSET.wi), np.asarray(MSET.wo)
    want = sum(np.asarray(get_model(n).eval(get_model(n).params_from(p), wi @ rot.T, wo @ rot.T))
               for n, p in recipe.components)
    np.testing.assert_allclose(np.asarray(mat.evaluate(wi, wo)), want, rtol=1e-12, atol=1e-300)


def test_the_rotated_target_is_sampled_and_rendered_in_its_tangent_frame():
    """`Material.sample` (what the fitter sees) and the renderer's surface give the data in the material's
    tangent frame: the unrotated components."""
    from brdffit.render.scene import from_measured

    (mat,) = load_materials("synthetic:brushed-steel-rotated")
    assert mat.tangent_angle == synthetic.RECIPES["brushed-steel-rotated"].tangent_angle != 0
    comps = synthetic.RECIPES["brushed-steel-rotated"].components
    wi, wo = np.asarray(MSET.wi), np.asarray(MSET.wo)
    want = sum(np.asarray(get_model(n).eval(get_model(n).params_from(p), wi, wo)) for n, p in comps)
    np.testing.assert_allclose(np.asarray(mat.sample(MSET)), want, rtol=1e-12, atol=1e-300)
    (noisy,) = load_materials("synthetic:brushed-steel-rotated?noise=0.1&seed=2")
    ratio = np.asarray(noisy.sample(MSET)) / want
    np.testing.assert_allclose(ratio[:, 0], ratio[:, 2], rtol=1e-12)  # one noise factor per bin, same frame
    surface = from_measured(mat)
    assert surface.anisotropic
    got = np.asarray(surface.brdf(jnp.asarray(wi[:500], jnp.float32), jnp.asarray(wo[:500], jnp.float32)))
    np.testing.assert_allclose(got, want[:500], rtol=2e-3, atol=1e-6 * want.max())
