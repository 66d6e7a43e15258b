"""Renderer-native models (brdffit/models/renderer.py) against the renderers' own definitions: `gltf-pbr`
against an independent numpy transcription of glTF 2.0 Appendix B with KHR_materials_specular, and
`mitsuba-roughconductor` against Mitsuba 3's `roughconductor` eval; and both fitted by the engine."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import float32_rounded, mitsuba_f, uniform_hemisphere

import brdffit  # noqa: F401
from brdffit.data.sources import Material
from brdffit.models import get_model

N_PAIRS = 800


def _pairs(n, seed):
    """n random direction pairs over the upper hemisphere (uniform in cos θ, φ), rounded to float32; half of
    them with wo near the mirror direction of wi, where specular lobes are large."""
    rng = np.random.default_rng(seed)
    wi, wo = uniform_hemisphere(rng, n), uniform_hemisphere(rng, n)
    k = n // 2
    mirror = wi[:k] * np.array([-1.0, -1.0, 1.0]) + rng.normal(scale=0.05, size=(k, 3))
    mirror[:, 2] = np.abs(mirror[:, 2]) + 0.02
    wo[:k] = mirror / np.linalg.norm(mirror, axis=-1, keepdims=True)
    return float32_rounded(wi), float32_rounded(wo)


# ------------------------------------------------------------------------------------------ glTF 2.0


def gltf_reference(p, wi, wo):
    """glTF 2.0 specification, Appendix B (B.3.2 specular_brdf with separable Smith V, B.3.3 diffuse_brdf, B.3.4
    fresnel_mix / conductor_fresnel, B.3.5 mix by metallic) with KHR_materials_specular's ratified
    dielectric_f0 = min(0.04 specularColor, 1) specular, dielectric_f90 = specular and the diffuse weighted by
    1 − max_value(dielectric_fresnel). Written from the spec in numpy, independently of the model's code."""
    n_l, n_v = wi[:, 2], wo[:, 2]
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    n_h = h[:, 2]
    v_h = np.abs(np.sum(wo * h, -1))
    a = p["roughness"] ** 2
    a2 = a * a
    d = a2 * (n_h > 0) / (np.pi * (n_h**2 * (a2 - 1) + 1) ** 2)
    vis = (2 * n_l / (n_l + np.sqrt(a2 + (1 - a2) * n_l**2))) * (2 * n_v / (n_v + np.sqrt(a2 + (1 - a2) * n_v**2)))
    vis = vis / (4 * n_l * n_v)
    spec = (vis * d)[:, None]
    fw = ((1 - v_h) ** 5)[:, None]
    c = np.asarray(p["base_color"], float)
    f0 = np.minimum(0.04 * np.asarray(p["specular_color"], float), 1.0) * p["specular"]
    f90 = p["specular"]
    fres = f0 + (f90 - f0) * fw  # mix(dielectric_f0, dielectric_f90, fresnel_w)
    dielectric = fres * spec + (1 - fres.max(-1, keepdims=True)) * c / np.pi
    metal = (c + (1 - c) * fw) * spec
    return (1 - p["metallic"]) * dielectric + p["metallic"] * metal


GLTF_CASES = [
    dict(base_color=[0.8, 0.3, 0.1], metallic=0.0, roughness=0.5, specular=1.0, specular_color=[1, 1, 1]),
    dict(base_color=[0.9, 0.7, 0.3], metallic=1.0, roughness=0.25, specular=1.0, specular_color=[1, 1, 1]),
    dict(base_color=[0.2, 0.5, 0.7], metallic=0.4, roughness=0.7, specular=0.6, specular_color=[2.0, 1.0, 0.3]),
    dict(base_color=[0.5, 0.5, 0.5], metallic=0.0, roughness=0.35, specular=0.8, specular_color=[30.0, 10.0, 1.0]),
    dict(base_color=[0.6, 0.1, 0.1], metallic=0.0, roughness=0.9, specular=0.0, specular_color=[1, 1, 1]),
]


@pytest.mark.parametrize("case", range(len(GLTF_CASES)))
def test_gltf_pbr_is_appendix_b(case):
    p = GLTF_CASES[case]
    m = get_model("gltf-pbr")
    wi, wo = _pairs(N_PAIRS, 10 + case)
    ours = np.asarray(m.eval(m.params_from({k: v for k, v in p.items()}), jnp.asarray(wi), jnp.asarray(wo)))
    ref = gltf_reference(p, wi, wo)
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-14)
    assert ref.max() > 0.1  # not vacuous


def test_gltf_pbr_physics():
    """Reciprocal, non-negative, zero below the horizon; specular = 0, metallic = 0 is Lambert."""
    m = get_model("gltf-pbr")
    wi, wo = (v / np.linalg.norm(v, axis=-1, keepdims=True) for v in _pairs(400, 3))  # exactly unit (float64)
    p = m.params_from(GLTF_CASES[2])
    a, b = np.asarray(m.eval(p, wi, wo)), np.asarray(m.eval(p, wo, wi))
    np.testing.assert_allclose(a, b, rtol=1e-12)
    assert a.min() >= 0
    below = wo * np.array([1, 1, -1])
    assert np.all(np.asarray(m.eval(p, wi, below)) == 0)
    lam = np.asarray(m.eval(m.params_from(GLTF_CASES[4]), wi, wo))
    np.testing.assert_allclose(lam, np.broadcast_to(np.array([0.6, 0.1, 0.1]) / np.pi, lam.shape), rtol=1e-14)


# ------------------------------------------------------------------------------------------ Mitsuba 3

ROUGHCONDUCTOR_CASES = [
    dict(specular_reflectance=[1.0, 1.0, 1.0], alpha=0.05, eta=[0.143, 0.374, 1.442], k=[3.983, 2.385, 1.603]),
    dict(specular_reflectance=[0.9, 0.6, 0.4], alpha=0.3, eta=[1.657, 0.880, 0.521], k=[9.224, 6.270, 4.837]),
    dict(specular_reflectance=[0.5, 0.7, 0.9], alpha=0.8, eta=[1.5, 1.8, 2.2], k=[0.1, 0.5, 1.0]),
]


@pytest.mark.parametrize("case", range(len(ROUGHCONDUCTOR_CASES)))
def test_mitsuba_roughconductor_is_mitsuba(case):
    mi = pytest.importorskip("mitsuba", reason="mitsuba 3 is not importable")
    mi.set_variant("scalar_rgb")
    p = ROUGHCONDUCTOR_CASES[case]
    bsdf = mi.load_dict(
        {
            "type": "roughconductor",
            "distribution": "ggx",
            "alpha": p["alpha"],
            "eta": {"type": "rgb", "value": p["eta"]},
            "k": {"type": "rgb", "value": p["k"]},
            "specular_reflectance": {"type": "rgb", "value": p["specular_reflectance"]},
        }
    )
    wi, wo = _pairs(N_PAIRS, 20 + case)
    ref = mitsuba_f(bsdf, wi, wo)
    m = get_model("mitsuba-roughconductor")
    ours = np.asarray(jax.jit(m.eval)(m.params_from(p), jnp.asarray(wi), jnp.asarray(wo)))
    big = ref > 1e-6 * ref.max()
    assert big.mean() > 0.3
    rel = np.abs(ours[big] - ref[big]) / ref[big]
    assert rel.max() < 1e-4, rel.max()  # Mitsuba computes in float32


# ------------------------------------------------------------------------------------------ fitting


def _synthetic(model_name, params, name):
    m = get_model(model_name)
    p = m.params_from(params)
    return Material(name=name, source="test", kind="synthetic", evaluate=lambda wi, wo: m.eval(p, wi, wo))


def test_fit_mitsuba_roughconductor_recovers_its_own_params():
    from brdffit.fit import FitConfig, fit_material

    truth = dict(specular_reflectance=[0.9, 0.8, 0.6], alpha=0.2, eta=[0.2, 0.9, 1.1], k=[3.9, 2.4, 2.1])
    mat = _synthetic("mitsuba-roughconductor", truth, "rc")
    res = fit_material(mat, "mitsuba-roughconductor", FitConfig(full_stride=(3, 6, 12), coarse_stride=(4, 12, 24)))
    assert res.error < 1e-4  # its own model: a near-perfect fit
    assert abs(res.params["alpha"] - 0.2) < 0.01


def test_fit_gltf_pbr_recovers_its_own_params():
    """gltf-pbr has no linear albedo; the engine fits all nine coordinates directly (brdffit.fit.direct): a
    metal/dielectric mix with a coloured specular comes back parameter for parameter. (A pure metal has exact
    twins — a dielectric whose clamped F0 = min(0.04·specular_color, 1)·specular reaches 1 in one channel has
    no diffuse term and a coloured Schlick lobe — so only its BRDF is determined; docs/export.md.)"""
    from brdffit.fit import FitConfig, fit_material

    truth = GLTF_CASES[2]
    mat = _synthetic("gltf-pbr", truth, "g")
    res = fit_material(mat, "gltf-pbr", FitConfig(full_stride=(2, 3, 6), coarse_stride=(3, 6, 12)))
    assert res.error < 1e-6, res
    m = get_model("gltf-pbr")
    wi, wo = _pairs(N_PAIRS, 42)
    wi, wo = jnp.asarray(wi), jnp.asarray(wo)
    want = np.asarray(m.eval(m.params_from(truth), wi, wo))
    np.testing.assert_allclose(np.asarray(m.eval(m.params_from(res.params), wi, wo)), want, rtol=1e-3,
                               atol=1e-4 * want.max())
    for n in truth:
        np.testing.assert_allclose(res.params[n], truth[n], rtol=1e-3, atol=1e-5, err_msg=n)
