"""Anisotropic models (brdffit.models.aniso): independent numpy transcriptions in angle form, the isotropic
siblings at equal roughnesses, the rotation-by-π symmetry the 4-D sets use, and fits on the 4-D sets."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import random_pairs
from scipy.special import erf
from test_models_post_ngan import _cook_fresnel, _lambda_student_t_ref

from brdffit.models import get_model

ANISO = ("ward-aniso", "ggx-aniso", "beckmann-aniso", "ashikhmin-shirley-aniso", "student-t-aniso")


def _angles(w):
    """(tan²θ, cos²φ, sin²φ) of unit vectors (N, 3)."""
    s2 = w[:, 0] ** 2 + w[:, 1] ** 2
    phi = np.arctan2(w[:, 1], w[:, 0])
    return s2 / w[:, 2] ** 2, np.cos(phi) ** 2, np.sin(phi) ** 2


def _half(wi, wo):
    h = wi + wo
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def _alpha_w(w, ax, ay):
    """Projected roughness α(ω) = √(cos²φ αx² + sin²φ αy²) (Heitz 2014, Eq. 80)."""
    _, c2, s2 = _angles(w)
    return np.sqrt(c2 * ax**2 + s2 * ay**2)


def _slope_term(h, ax, ay):
    t2, c2, s2 = _angles(h)
    return t2 * (c2 / ax**2 + s2 / ay**2)


def ref_ward(p, wi, wo):
    ax, ay = float(p["alpha_x"]), float(p["alpha_y"])
    h = _half(wi, wo)
    return np.exp(-_slope_term(h, ax, ay)) / (4 * np.pi * ax * ay * np.sqrt(wi[:, 2] * wo[:, 2]))


def _schlick(f0, x):
    return f0 + (1 - f0) * (1 - x) ** 5


def ref_ggx(p, wi, wo):
    ax, ay, f0 = float(p["alpha_x"]), float(p["alpha_y"]), float(p["f0"])
    h = _half(wi, wo)
    d = 1 / (np.pi * ax * ay * h[:, 2] ** 4 * (1 + _slope_term(h, ax, ay)) ** 2)
    lam = lambda w: (-1 + np.sqrt(1 + _alpha_w(w, ax, ay) ** 2 * _angles(w)[0])) / 2  # noqa: E731
    g2 = 1 / (1 + lam(wi) + lam(wo))
    return d * g2 * _schlick(f0, np.sum(h * wi, -1)) / (4 * wi[:, 2] * wo[:, 2])


def ref_beckmann(p, wi, wo):
    ax, ay, f0 = float(p["alpha_x"]), float(p["alpha_y"]), float(p["f0"])
    h = _half(wi, wo)
    d = np.exp(-_slope_term(h, ax, ay)) / (np.pi * ax * ay * h[:, 2] ** 4)

    def lam(w):
        a = 1 / (_alpha_w(w, ax, ay) * np.sqrt(_angles(w)[0]))
        return (erf(a) - 1) / 2 + np.exp(-a * a) / (2 * a * np.sqrt(np.pi))

    g2 = 1 / (1 + lam(wi) + lam(wo))
    return d * g2 * _schlick(f0, np.sum(h * wi, -1)) / (4 * wi[:, 2] * wo[:, 2])


def ref_as(p, wi, wo):
    """Ashikhmin & Shirley 2000 Eqs. 4–5 in their angle form: exponent nu cos²φh + nv sin²φh."""
    nu, nv, rs = float(p["nu"]), float(p["nv"]), float(p["rs"])
    h = _half(wi, wo)
    _, c2, s2 = _angles(h)
    hk = np.sum(h * wi, -1)
    spec = np.sqrt((nu + 1) * (nv + 1)) / (8 * np.pi) * h[:, 2] ** (nu * c2 + nv * s2)
    spec = spec * _schlick(rs, hk) / (hk * np.maximum(wi[:, 2], wo[:, 2]))
    diff = 28 / (23 * np.pi) * (1 - rs) * (1 - (1 - wi[:, 2] / 2) ** 5) * (1 - (1 - wo[:, 2] / 2) ** 5)
    return np.asarray(p["rd"])[None, :] * diff[:, None] + np.asarray(p["ks"])[None, :] * spec[:, None]


def ref_student_t(p, wi, wo):
    ax, ay, g, eta = (float(p[k]) for k in ("alpha_x", "alpha_y", "gamma", "eta"))
    h = _half(wi, wo)
    d = 1 / (np.pi * ax * ay * h[:, 2] ** 4 * (1 + _slope_term(h, ax, ay) / (g - 1)) ** g)
    lam = lambda w: np.vectorize(lambda c, a: float(_lambda_student_t_ref(c, a, g)))(w[:, 2], _alpha_w(w, ax, ay))  # noqa: E731
    g2 = 1 / (1 + lam(wi)) / (1 + lam(wo))
    return d * g2 * _cook_fresnel(eta, np.sum(h * wi, -1)) / (4 * wi[:, 2] * wo[:, 2])


REF = {"ward-aniso": ref_ward, "ggx-aniso": ref_ggx, "beckmann-aniso": ref_beckmann,
       "ashikhmin-shirley-aniso": ref_as, "student-t-aniso": ref_student_t}
SHAPES = {
    "ward-aniso": [{"alpha_x": 0.05, "alpha_y": 0.3}, {"alpha_x": 0.4, "alpha_y": 0.1}],
    "ggx-aniso": [{"alpha_x": 0.05, "alpha_y": 0.3, "f0": 0.3}, {"alpha_x": 0.7, "alpha_y": 0.2, "f0": 0.9}],
    "beckmann-aniso": [{"alpha_x": 0.08, "alpha_y": 0.3, "f0": 0.3}, {"alpha_x": 0.6, "alpha_y": 0.25, "f0": 0.9}],
    "ashikhmin-shirley-aniso": [{"nu": 10.0, "nv": 500.0, "rs": 0.1, "rd": [0.2, 0.3, 0.4]},
                                {"nu": 2000.0, "nv": 50.0, "rs": 0.8, "rd": [0.5, 0.1, 0.0]}],
    "student-t-aniso": [{"alpha_x": 0.1, "alpha_y": 0.4, "gamma": 1.8, "eta": 1.5},
                        {"alpha_x": 0.5, "alpha_y": 0.2, "gamma": 5.0, "eta": 2.5}],
}


def _positive(n, seed):
    wi, wo = random_pairs(n, seed=seed, grazing=False)
    return wi, wo


@pytest.mark.parametrize("name", ANISO)
def test_formula_matches_independent_transcription(name):
    model = get_model(name)
    n = 400 if name == "student-t-aniso" else 2000  # its reference Λ is a scipy quad per direction
    wi, wo = _positive(n, 5)
    ev = jax.jit(model.eval)
    for i, shape in enumerate(SHAPES[name]):
        base = {} if name == "ashikhmin-shirley-aniso" else {"kd": [0.0, 0.0, 0.0]}
        p = model.params_from(dict(base, ks=[1.0, 0.5, 0.25], **shape))
        ours = np.asarray(ev(p, jnp.asarray(wi), jnp.asarray(wo)))
        ref = REF[name]({k: np.asarray(v) for k, v in p.items()}, wi, wo)
        if ref.ndim == 1:
            ref = ref[:, None] * np.array([1.0, 0.5, 0.25])
        assert np.mean(ref[:, 0] > 1e-6) > 0.1, (name, i)
        # atol: values below 1e-14 of the peak (e.g. 1e-123 at nu = 2000), where the reference's ln h_z (h_z near 1)
        # is the less accurate side
        np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-14 * np.max(ref), err_msg=f"{name} #{i}")


SIBLING_SHAPES = {
    "ward-aniso": ({"alpha": 0.2}, {"alpha_x": 0.2, "alpha_y": 0.2}),
    "ggx-aniso": ({"alpha": 0.2, "f0": 0.4}, {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 0.4}),
    "beckmann-aniso": ({"alpha": 0.3, "f0": 0.4}, {"alpha_x": 0.3, "alpha_y": 0.3, "f0": 0.4}),
    "student-t-aniso": ({"alpha": 0.2, "gamma": 2.5, "eta": 1.7}, {"alpha_x": 0.2, "alpha_y": 0.2, "gamma": 2.5,
                                                                   "eta": 1.7}),
    "ashikhmin-shirley-aniso": ({"n": 80.0, "rs": 0.3}, {"nu": 80.0, "nv": 80.0, "rs": 0.3}),
}


@pytest.mark.parametrize("name", ANISO)
def test_equal_roughnesses_give_the_isotropic_sibling(name):
    """ward, ggx, beckmann, student-t: the whole model; ashikhmin-shirley: the specular lobe (the anisotropic
    model has the paper's coupled diffuse term where Ngan's isotropic one has a Lambertian kd)."""
    model = get_model(name)
    sibling = get_model(dict(model.counterparts)["isotropic"])
    iso, aniso = SIBLING_SHAPES[name]
    wi, wo = random_pairs(2000, seed=9)
    wi, wo = jnp.asarray(wi), jnp.asarray(wo)
    albedo = {"kd": [0.1, 0.2, 0.3], "ks": [0.5, 0.6, 0.7]}
    mine = {"ks": albedo["ks"], "rd": [0.0, 0.0, 0.0]} if "rd" in model.param_names else albedo
    ours = model.eval(model.params_from({**mine, **aniso}), wi, wo)
    theirs = sibling.eval(sibling.params_from({**albedo, **iso}), wi, wo)
    if name == "ashikhmin-shirley-aniso":
        theirs = theirs - np.array(albedo["kd"]) / np.pi * (np.asarray(wi[:, 2:3]) > 0) * (np.asarray(wo[:, 2:3]) > 0)
    np.testing.assert_allclose(np.asarray(ours), np.asarray(theirs), rtol=1e-11, atol=1e-14)


@pytest.mark.parametrize("name", ANISO)
def test_invariant_under_rotation_by_pi_and_anisotropic(name):
    """f(R_π wi, R_π wo) = f(wi, wo) (the 4-D sets' φh half range, docs/metric.md), while a rotation by π/2
    changes it (the model is anisotropic at the params tried)."""
    model = get_model(name)
    p = model.params_from(SHAPES[name][0])
    wi, wo = _positive(500, 2)
    rot = lambda w, a: np.stack([np.cos(a) * w[:, 0] - np.sin(a) * w[:, 1],  # noqa: E731
                                 np.sin(a) * w[:, 0] + np.cos(a) * w[:, 1], w[:, 2]], -1)
    ev = jax.jit(model.eval)
    f = np.asarray(ev(p, jnp.asarray(wi), jnp.asarray(wo)))
    np.testing.assert_allclose(np.asarray(ev(p, jnp.asarray(rot(wi, np.pi)), jnp.asarray(rot(wo, np.pi)))), f,
                               rtol=1e-9, atol=1e-300)
    g = np.asarray(ev(p, jnp.asarray(rot(wi, np.pi / 2)), jnp.asarray(rot(wo, np.pi / 2))))
    assert np.max(np.abs(g - f) / (np.abs(f) + 1e-12)) > 0.1
    assert model.anisotropic and "anisotropic" in model.tags
