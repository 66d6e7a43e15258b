"""BRDF models: formulas (against independent numpy transcriptions of docs/models.md), reciprocity, positivity,
horizon, white-furnace albedo (deterministic product Gauss–Legendre quadrature), AD safety, the microfacet
family and its names."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import albedos, random_pairs
from scipy.special import erf

import brdffit  # noqa: F401  (float64)
import brdffit.models.classic  # noqa: F401  (registers)
import brdffit.models.disney as disney
import brdffit.models.microfacet as mf
import brdffit.models.oren_nayar  # noqa: F401
from brdffit.models import REGISTRY, LinearModel, UnknownModelError

CLASSIC = ("lambert", "ward", "ward-duer", "blinn-phong", "phong", "lafortune", "ashikhmin-shirley")
MICRO = ("cook-torrance", "ggx", "beckmann")
FITTED = CLASSIC + MICRO
# a spread of the composable family: every NDF, every G, every Fresnel, and a few mixed combinations
COMPOSITES = tuple(
    dict.fromkeys(
        [f"microfacet:{n}:smith-correlated:schlick" for n in mf.NDF_CHOICES]
        + [f"microfacet:ggx:{g}:schlick" for g in mf.SHADOWING_CHOICES]
        + [f"microfacet:ggx:smith-correlated:{f}" for f in mf.FRESNEL_CHOICES]
        + [
            "microfacet:phong:cook-torrance:dielectric",
            "microfacet:phong:smith-separable:none",
            "microfacet:beckmann:smith-separable:conductor",
            "microfacet:beckmann:kelemen:schlick",
            "microfacet:gtr:kelemen:none",
            "microfacet:gtr:smith-separable:dielectric",
        ]
    )
)
OTHERS = ("microfacet", "oren-nayar", "disney")


def get(name):
    if name.startswith("microfacet"):
        return mf.microfacet_from_name(name)
    return REGISTRY[name]


ALL = FITTED + OTHERS + COMPOSITES


def random_params(model, rng):
    p = {}
    for q in model.params:
        hi = q.upper if np.isfinite(q.upper) else 2 * q.default
        lo = q.lower
        if q.name == "n":
            v = np.exp(rng.uniform(np.log(1.0), np.log(300.0), q.shape))  # keep lobes wide enough to matter
        elif q.name in ("alpha", "m"):
            v = rng.uniform(0.05, 1.0, q.shape)
        else:
            v = rng.uniform(lo, hi, q.shape)
        p[q.name] = jnp.asarray(v, dtype=jnp.float64)
    return p


# ------------------------------------------------------------------ formulas (docs/models.md, numpy)


def _schlick(f0, c):
    return f0 + (1 - f0) * (1 - c) ** 5


def ref_lobe(name, p, wi, wo):
    p = {k: np.asarray(v) for k, v in p.items()}
    ci, co = wi[:, 2], wo[:, 2]
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
    ch = h[:, 2]
    tan2h = np.tan(np.arccos(ch)) ** 2
    hwi = np.sum(h * wi, -1)
    hwo = np.sum(h * wo, -1)

    def d_beck(a):
        return np.exp(-tan2h / a**2) / (np.pi * a**2 * ch**4)

    def lam_ggx(c, a):
        return (-1 + np.sqrt(1 + a**2 * np.tan(np.arccos(c)) ** 2)) / 2

    def lam_beck(c, a):
        x = 1 / (a * np.tan(np.arccos(c)))
        return (erf(x) - 1) / 2 + np.exp(-(x**2)) / (2 * x * np.sqrt(np.pi))

    if name == "ward":
        a = p["alpha"]
        return np.exp(-tan2h / a**2) / (4 * np.pi * a**2 * np.sqrt(ci * co))
    if name == "ward-duer":
        a = p["alpha"]
        return np.exp(-tan2h / a**2) / (4 * np.pi * a**2 * ci * co)
    if name == "blinn-phong":
        n = p["n"]
        return (n + 2) / (2 * np.pi) * ch**n
    if name == "phong":
        n = p["n"]
        r = 2 * wi[:, 2:3] * np.array([0, 0, 1.0]) - wi
        return (n + 2) / (2 * np.pi) * np.maximum(0, np.sum(r * wo, -1)) ** n
    if name == "lafortune":
        cxy, cz, n = p["cxy"], p["cz"], p["n"]
        base = np.maximum(0, cxy * (wi[:, 0] * wo[:, 0] + wi[:, 1] * wo[:, 1]) + cz * ci * co)
        return base**n * (n + 2) / (2 * np.pi * max(abs(cz), abs(cxy)) ** n)
    if name == "cook-torrance":
        m, f0 = p["m"], p["f0"]
        g = np.minimum(1, np.minimum(2 * ch * co / hwo, 2 * ch * ci / hwi))
        return d_beck(m) * g * _schlick(f0, hwi) / (np.pi * ci * co)
    if name == "ashikhmin-shirley":
        n, rs = p["n"], p["rs"]
        return (n + 1) / (8 * np.pi) * ch**n * _schlick(rs, hwi) / (hwi * np.maximum(ci, co))
    if name == "ggx":
        a, f0 = p["alpha"], p["f0"]
        d = a**2 / (np.pi * (ch**2 * (a**2 - 1) + 1) ** 2)
        g = 1 / (1 + lam_ggx(ci, a) + lam_ggx(co, a))
        return d * g * _schlick(f0, hwi) / (4 * ci * co)
    if name == "beckmann":
        a, f0 = p["alpha"], p["f0"]
        g = 1 / (1 + lam_beck(ci, a) + lam_beck(co, a))
        return d_beck(a) * g * _schlick(f0, hwi) / (4 * ci * co)
    raise KeyError(name)


@pytest.mark.parametrize("name", FITTED)
def test_fitted_formula_matches_design(name):
    model = REGISTRY[name]
    assert isinstance(model, LinearModel) and model.fitted
    rng = np.random.default_rng(3)
    wi, wo = random_pairs(400, seed=4, grazing=False)
    keep = (wi[:, 2] > 0.02) & (wo[:, 2] > 0.02)
    wi, wo = wi[keep], wo[keep]
    for _ in range(3):
        p = random_params(model, rng)
        f = np.asarray(model.eval(p, jnp.asarray(wi), jnp.asarray(wo)))
        ref = np.asarray(p["kd"]) / np.pi + (
            np.asarray(p["ks"]) * ref_lobe(name, p, wi, wo)[:, None] if model.has_lobe else 0.0
        )
        np.testing.assert_allclose(f, np.broadcast_to(ref, f.shape), rtol=1e-10, atol=1e-12 * np.max(ref))
        if model.has_lobe:
            lobe = np.asarray(model.lobe(p, jnp.asarray(wi), jnp.asarray(wo)))
            assert lobe.shape == wi.shape
            np.testing.assert_allclose(lobe[:, 0], ref_lobe(name, p, wi, wo), rtol=1e-10, atol=1e-300)


def test_fitted_param_names_and_bounds():
    names = {m: REGISTRY[m].param_names for m in FITTED}
    assert names["lambert"] == ("kd",)
    assert names["ward"] == names["ward-duer"] == ("kd", "ks", "alpha")
    assert names["blinn-phong"] == names["phong"] == ("kd", "ks", "n")
    assert names["lafortune"] == ("kd", "ks", "cxy", "cz", "n")
    assert names["cook-torrance"] == ("kd", "ks", "m", "f0")
    assert names["ashikhmin-shirley"] == ("kd", "ks", "n", "rs")
    assert names["ggx"] == names["beckmann"] == ("kd", "ks", "alpha", "f0")
    b = lambda m, q: (REGISTRY[m].param(q).lower, REGISTRY[m].param(q).upper)
    assert b("ward-duer", "alpha") == (0.001, 1.0)
    assert b("phong", "n") == b("lafortune", "n") == b("ashikhmin-shirley", "n") == (0.5, 1e6)
    assert b("lafortune", "cxy") == (-1.0, 1.0) and b("lafortune", "cz") == (0.0, 1.0)
    assert b("ashikhmin-shirley", "rs") == (0.0, 1.0)
    assert b("cook-torrance", "m") == (0.001, 1.5) and b("cook-torrance", "f0") == (0.0, 1.0)
    assert b("ggx", "alpha") == b("beckmann", "alpha") == (0.001, 1.5)
    for m in FITTED:
        assert REGISTRY[m].fitted and REGISTRY[m].reciprocal
    assert not get("microfacet").fitted


# ------------------------------------------------------------ reciprocity, positivity, horizon


def test_lafortune_scale_invariance():
    m = REGISTRY["lafortune"]
    wi, wo = random_pairs(200, seed=5)
    base = m.params_from({"kd": [0.1, 0.2, 0.3], "ks": [1, 1, 1], "cxy": -0.8, "cz": 0.6, "n": 20.0})
    scaled = dict(base, cxy=jnp.asarray(-0.4), cz=jnp.asarray(0.3))
    np.testing.assert_allclose(m.eval(base, wi, wo), m.eval(scaled, wi, wo), rtol=1e-12)
    # Cxy = −Cz is the Phong lobe
    ph = REGISTRY["phong"].params_from({"kd": [0.1, 0.2, 0.3], "ks": [1, 1, 1], "n": 20.0})
    lp = dict(base, cxy=jnp.asarray(-0.7), cz=jnp.asarray(0.7))
    np.testing.assert_allclose(m.eval(lp, wi, wo), REGISTRY["phong"].eval(ph, wi, wo), rtol=1e-12)


# --------------------------------------------------------------------- white furnace (albedo)


THETA_I = np.radians([0.0, 30.0, 60.0, 80.0, 89.0])


def _furnace_cases():
    """(model name, roughness param, values, width fn, fixed params making F = 1)"""
    ph = lambda n: np.sqrt(2 / (n + 2))
    yield "lambert", None, [None], lambda v: 1.0, {"kd": 1.0}
    yield "phong", "n", [0.5, 5.0, 50.0, 1e3, 1e5], ph, {"kd": 0.0, "ks": 1.0}
    yield "ashikhmin-shirley", "n", [0.5, 5.0, 50.0, 1e3, 1e5], ph, {"kd": 0.0, "ks": 1.0, "rs": 1.0}
    for m in ("ggx", "beckmann"):
        yield m, "alpha", [0.01, 0.05, 0.2, 0.6, 1.0, 1.5], lambda a: a, {"kd": 0.0, "ks": 1.0, "f0": 1.0}
    for nd in ("ggx", "beckmann"):
        for g in ("smith-separable", "smith-correlated"):
            yield f"microfacet:{nd}:{g}:none", "alpha", [0.05, 0.2, 0.6, 1.5], lambda a: a, {"ks": 1.0}
    for gam in (1.0, 3.0):
        yield "microfacet:gtr:smith-correlated:none", "alpha", [0.05, 0.5], lambda a: a, {"gamma": gam}


def test_energy_conserving_flags():
    ec = {n for n in ALL if get(n).energy_conserving}
    assert ec == {
        "lambert",
        "phong",
        "ashikhmin-shirley",
        "ggx",
        "beckmann",
        "microfacet",
        "microfacet:beckmann:smith-correlated:schlick",
        "microfacet:ggx:smith-separable:schlick",
        "microfacet:ggx:smith-correlated:schlick",
        "microfacet:gtr:smith-correlated:schlick",
        "microfacet:student-t:smith-correlated:schlick",
        "microfacet:ggx:smith-correlated:none",
        "microfacet:ggx:smith-correlated:dielectric",
        "microfacet:ggx:smith-correlated:conductor",
        "microfacet:beckmann:smith-separable:conductor",
        "microfacet:gtr:smith-separable:dielectric",
    }


@pytest.mark.parametrize("case", list(_furnace_cases()), ids=lambda c: f"{c[0]}-{c[4]}")
def test_white_furnace(case):
    name, key, values, width, fixed = case
    model = get(name)
    assert model.energy_conserving
    configs = []
    for v in values:
        p = model.params_from(dict(fixed, **({key: v} if key else {})))
        configs += [(p, t, width(v)) for t in THETA_I]
    a = albedos(model, configs, n=8 if ":gtr:" in name else 14).reshape(len(values), len(THETA_I))
    assert np.all(a <= 1.0 + 1e-3), a
    assert np.all(a > 0)
    if name == "lambert":
        np.testing.assert_allclose(a, 1.0, atol=1e-6)  # the quadrature itself is exact to 1e-6
    if name == "phong":
        np.testing.assert_allclose(a[:, 0], 1.0, atol=1e-4)  # Lewis: 1 at normal incidence
    if name in ("ggx", "beckmann"):
        assert a[0, 0] > 0.999  # α = 0.01: (almost) nothing lost at normal incidence


def test_not_energy_conserving_counterexamples():
    """The models not flagged energy conserving do exceed albedo 1 somewhere (documented in their modules)."""
    cases = [
        ("ward", {"alpha": 0.4}, np.radians(89.9), 0.4),
        ("ward-duer", {"alpha": 0.05}, np.radians(89.0), 0.05),
        ("blinn-phong", {"n": 100.0}, 0.0, np.sqrt(2 / 102)),
        ("cook-torrance", {"m": 0.05, "f0": 1.0}, 0.0, 0.05),
    ]
    for name, shape, t, w in cases:
        m = REGISTRY[name]
        assert not m.energy_conserving
        a = albedos(m, [(m.params_from(dict(shape, kd=0.0, ks=1.0)), t, w)])[0]
        assert a > 1.2, (name, a)


# ------------------------------------------------------------------------------------ AD safety


def test_jvp_shape_params_finite():
    wi, wo = random_pairs(60, seed=9)
    extra = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 1e-9], [0.8, 0.0, 0.6]])
    wi = jnp.asarray(np.concatenate([wi, extra]))
    wo = jnp.asarray(np.concatenate([wo, extra * np.array([-1, 1, 1])]))
    setups = {
        "ward": [{"alpha": 0.001}, {"alpha": 1.0}],
        "ward-duer": [{"alpha": 0.001}, {"alpha": 1.0}],
        "blinn-phong": [{"n": 0.5}, {"n": 1e5}, {"n": 1e6}],
        "phong": [{"n": 0.5}, {"n": 1e5}, {"n": 1e6}],
        "lafortune": [{"cxy": -1.0, "cz": 1.0, "n": 1e5}, {"cxy": 0.0, "cz": 0.0, "n": 3.0}],
        "ashikhmin-shirley": [{"n": 1e5, "rs": 0.0}, {"n": 0.5, "rs": 1.0}],
        "cook-torrance": [{"m": 0.001, "f0": 0.0}, {"m": 1.5, "f0": 1.0}],
        "ggx": [{"alpha": 0.001, "f0": 0.0}, {"alpha": 1.5, "f0": 1.0}],
        "beckmann": [{"alpha": 0.001, "f0": 0.0}, {"alpha": 1.5, "f0": 1.0}],
    }
    for name, shapes in setups.items():
        model = REGISTRY[name]
        for s in shapes:
            p = model.params_from(s)
            shape = {q.name: p[q.name] for q in model.shape_params}
            lobe = lambda sh, model=model, p=p: model.lobe(dict(p, **sh), wi, wo)
            for k in shape:
                tang = {q: jnp.zeros_like(v) if q != k else jnp.ones_like(v) for q, v in shape.items()}
                val, dv = jax.jvp(lobe, (shape,), (tang,))
                assert np.all(np.isfinite(val)) and np.all(np.isfinite(dv)), (name, s, k)
                assert np.all(np.asarray(val) >= 0)


def test_huge_exponent_values():
    """n = 1e5: the lobe at the peak is (n+2)/(2π) (no overflow) and the exact mirror direction is finite."""
    wi = jnp.asarray([[0.6, 0.0, 0.8]])
    wo = jnp.asarray([[-0.6, 0.0, 0.8]])
    for name in ("blinn-phong", "phong"):
        m = REGISTRY[name]
        v = m.lobe(m.params_from({"n": 1e5}), wi, wo)
        np.testing.assert_allclose(v, (1e5 + 2) / (2 * np.pi), rtol=1e-9)


# -------------------------------------------------------------------------- microfacet family


def test_microfacet_default_and_names():
    d = get("microfacet")
    assert d.name == "microfacet" and REGISTRY["microfacet"] is d
    assert d.param_names == ("alpha", "f0", "ks")
    m = mf.microfacet_from_name("microfacet:ggx:smith-separable:conductor")
    assert m.name == "microfacet:ggx:smith-separable:conductor" and m.name in REGISTRY
    assert mf.microfacet_from_name("microfacet:ggx:smith-separable:conductor") is m
    assert m.param_names == ("alpha", "eta", "k", "ks")
    assert mf.microfacet_from_name("microfacet:gtr").name == "microfacet:gtr:smith-correlated:schlick"
    assert mf.microfacet_from_name("microfacet:gtr").param_names == ("alpha", "gamma", "f0", "ks")
    assert mf.microfacet_from_name("microfacet:phong::dielectric").param_names == ("n", "eta", "ks")
    for bad in ("microfacet:foo", "microfacet:ggx:bar", "microfacet:ggx:implicit:baz", "microfacet:a:b:c:d"):
        with pytest.raises(UnknownModelError, match="valid"):
            mf.microfacet_from_name(bad)


def test_microfacet_matches_fitted_lobes_and_special_cases():
    wi, wo = random_pairs(200, seed=21)
    wi, wo = jnp.asarray(wi), jnp.asarray(wo)
    for nd in ("ggx", "beckmann"):
        fit = REGISTRY[nd]
        comp = get(f"microfacet:{nd}:smith-correlated:schlick")
        pf = fit.params_from({"kd": 0.0, "ks": [1.0, 0.5, 0.25], "alpha": 0.3, "f0": 0.2})
        pc = comp.params_from({"ks": [1.0, 0.5, 0.25], "alpha": 0.3, "f0": 0.2})
        np.testing.assert_allclose(comp.eval(pc, wi, wo), fit.eval(pf, wi, wo), rtol=1e-12)
    # GTR at γ = 2 is GGX
    g2 = get("microfacet:gtr:smith-separable:schlick")
    gg = get("microfacet:ggx:smith-separable:schlick")
    np.testing.assert_allclose(
        g2.eval(g2.params_from({"alpha": 0.3, "gamma": 2.0}), wi, wo),
        gg.eval(gg.params_from({"alpha": 0.3}), wi, wo),
        rtol=1e-12,
    )
    # implicit G: D F / 4
    im = get("microfacet:ggx:implicit:none")
    h = (wi + wo) / jnp.linalg.norm(wi + wo, axis=-1, keepdims=True)
    from brdffit.terms.ndf import d_ggx

    ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    np.testing.assert_allclose(
        im.eval(im.params_from({"alpha": 0.3}), wi, wo)[:, 0], jnp.where(ok, d_ggx(h[:, 2], 0.3) / 4, 0.0), rtol=1e-12
    )
    # conductor with k = 0 equals dielectric
    co = get("microfacet:ggx:smith-correlated:conductor")
    di = get("microfacet:ggx:smith-correlated:dielectric")
    np.testing.assert_allclose(
        co.eval(co.params_from({"eta": 1.7, "k": 0.0}), wi, wo),
        di.eval(di.params_from({"eta": 1.7}), wi, wo),
        rtol=1e-10,
        atol=1e-300,
    )


# ------------------------------------------------------------------------------------ Oren-Nayar


def _angles(w):
    return np.arccos(np.clip(w[:, 2], -1, 1)), np.arctan2(w[:, 1], w[:, 0])


def test_oren_nayar_formula():
    m = REGISTRY["oren-nayar"]
    assert m.param_names == ("kd", "sigma") and not m.fitted and m.reciprocal
    assert (m.param("sigma").lower, m.param("sigma").upper) == (0.0, np.pi / 2)
    wi, wo = random_pairs(500, seed=31, grazing=False)
    ti, pi_ = _angles(wi)
    to, po = _angles(wo)
    kd = np.array([0.9, 0.5, 0.2])
    for sigma in (0.0, 0.2, 0.5, 1.2):
        s2 = sigma**2
        a = 1 - 0.5 * s2 / (s2 + 0.33)
        b = 0.45 * s2 / (s2 + 0.09)
        ref = a + b * np.maximum(0, np.cos(pi_ - po)) * np.sin(np.maximum(ti, to)) * np.tan(np.minimum(ti, to))
        f = np.asarray(m.eval(m.params_from({"kd": kd, "sigma": sigma}), jnp.asarray(wi), jnp.asarray(wo)))
        np.testing.assert_allclose(f, kd / np.pi * ref[:, None], rtol=1e-10)
    lam = REGISTRY["lambert"]
    np.testing.assert_allclose(
        m.eval(m.params_from({"kd": kd, "sigma": 0.0}), wi, wo), lam.eval(lam.params_from({"kd": kd}), wi, wo)
    )


def test_oren_nayar_albedo():
    """Albedo A at normal incidence; A + B/2 > 1 at grazing incidence for small σ (not energy conserving)."""
    m = REGISTRY["oren-nayar"]
    assert not m.energy_conserving
    cfg = [(m.params_from({"kd": 1.0, "sigma": s}), t, 1.0) for s in (0.2, 1.0) for t in (0.0, np.radians(89.99))]
    a = albedos(m, cfg)
    for s, (a0, a90) in zip((0.2, 1.0), a.reshape(2, 2), strict=True):
        A = 1 - 0.5 * s * s / (s * s + 0.33)
        B = 0.45 * s * s / (s * s + 0.09)
        assert abs(a0 - A) < 1e-6
        assert abs(a90 - (A + B / 2)) < 2e-3
    assert a[1] > 1.01  # σ = 0.2, grazing


# --------------------------------------------------------------------------------------- Disney


def ref_disney(p, wi, wo):
    """Burley 2012 (§5, App. B), transcribed with angles in numpy (isotropic)."""
    p = {k: np.asarray(v, dtype=float) for k, v in p.items()}
    C = p["base_color"]
    ti, to = np.arccos(wi[:, 2]), np.arccos(wo[:, 2])
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
    th = np.arccos(h[:, 2])
    td = np.arccos(np.sum(h * wi, -1))
    S = lambda t: (1 - np.cos(t)) ** 5
    r = p["roughness"]
    fd90 = 0.5 + 2 * r * np.cos(td) ** 2
    fd = (1 + (fd90 - 1) * S(ti)) * (1 + (fd90 - 1) * S(to))
    fss90 = r * np.cos(td) ** 2
    fss = (1 + (fss90 - 1) * S(ti)) * (1 + (fss90 - 1) * S(to))
    ss = 1.25 * (fss * (1 / (np.cos(ti) + np.cos(to)) - 0.5) + 0.5)
    lum = 0.3 * C[0] + 0.6 * C[1] + 0.1 * C[2]
    tint = C / lum if lum > 0 else np.ones(3)
    lerp = lambda a, b, t: (1 - t) * a + t * b
    spec0 = lerp(p["specular"] * 0.08 * lerp(np.ones(3), tint, p["specular_tint"]), C, p["metallic"])
    a = max(0.001, r**2)
    D = a**2 / (np.pi * (a**2 * np.cos(th) ** 2 + np.sin(th) ** 2) ** 2)
    G1 = lambda t, al: 2 / (1 + np.sqrt(1 + al**2 * np.tan(t) ** 2))
    F = lerp(spec0[None], 1.0, S(td)[:, None])
    spec = (D * G1(ti, a) * G1(to, a) / (4 * np.cos(ti) * np.cos(to)))[:, None] * F
    ac = lerp(0.1, 0.001, p["clearcoat_gloss"])
    Dc = (ac**2 - 1) / (np.pi * np.log(ac**2) * (1 + (ac**2 - 1) * np.cos(th) ** 2))
    Fc = lerp(0.04, 1.0, S(td))
    cc = 0.25 * p["clearcoat"] * Dc * G1(ti, 0.25) * G1(to, 0.25) * Fc / (4 * np.cos(ti) * np.cos(to))
    sheen = (S(td) * p["sheen"])[:, None] * lerp(np.ones(3), tint, p["sheen_tint"])[None]
    diff = C[None] / np.pi * lerp(fd, ss, p["subsurface"])[:, None]
    return (diff + sheen) * (1 - p["metallic"]) + spec + cc[:, None]


def test_disney_formula():
    m = REGISTRY["disney"]
    assert m.param_names == (
        "base_color",
        "metallic",
        "subsurface",
        "specular",
        "specular_tint",
        "roughness",
        "sheen",
        "sheen_tint",
        "clearcoat",
        "clearcoat_gloss",
    )
    assert m.reciprocal and not m.fitted and not m.energy_conserving
    wi, wo = random_pairs(300, seed=41, grazing=False)
    keep = (wi[:, 2] > 0.02) & (wo[:, 2] > 0.02)
    wi, wo = wi[keep], wo[keep]
    rng = np.random.default_rng(42)
    ev = jax.jit(m.eval)
    for k in range(6):
        p = {q.name: jnp.asarray(rng.uniform(0, 1, q.shape)) for q in m.params}
        if k == 0:
            p["roughness"] = jnp.asarray(0.0)  # α clamped at 0.001
            p["base_color"] = jnp.zeros(3)  # C_tint = 1
        f = np.asarray(ev(p, jnp.asarray(wi), jnp.asarray(wo)))
        np.testing.assert_allclose(f, ref_disney(p, wi, wo), rtol=1e-9, atol=1e-12)


def test_disney_metallic_is_ggx_schlick():
    """metallic = 1, clearcoat = 0: exactly the GGX separable-Smith lobe with Schlick F0 = base colour."""
    m = REGISTRY["disney"]
    mfm = get("microfacet:ggx:smith-separable:schlick")
    wi, wo = random_pairs(300, seed=43)
    base = [0.9, 0.6, 0.3]
    for r in (0.1, 0.5, 0.9):
        p = m.params_from({"base_color": base, "metallic": 1.0, "roughness": r, "sheen": 1.0, "subsurface": 0.5})
        q = mfm.params_from({"alpha": r * r, "f0": base, "ks": 1.0})
        np.testing.assert_allclose(m.eval(p, wi, wo), mfm.eval(q, wi, wo), rtol=1e-12, atol=1e-300)
    comps = disney.disney_components(p, jnp.asarray(wi), jnp.asarray(wo))
    assert set(comps) == {"diffuse", "sheen", "specular", "clearcoat"}
    assert float(jnp.max(jnp.abs(comps["diffuse"]) + jnp.abs(comps["sheen"]))) == 0.0


def test_disney_jvp_and_not_energy_conserving():
    m = REGISTRY["disney"]
    wi, wo = random_pairs(60, seed=44)
    p = m.params_from({"clearcoat": 1.0, "sheen": 0.5})
    names = ("roughness", "clearcoat_gloss", "metallic", "subsurface")
    f = lambda x: m.eval(dict(p, **x), jnp.asarray(wi), jnp.asarray(wo))
    jvp = jax.jit(lambda x, t: jax.jvp(f, (x,), (t,)))
    for name in names:
        for v in (0.0, 0.5, 1.0):
            x = {k: jnp.asarray(v if k == name else 0.5) for k in names}
            t = {k: jnp.asarray(1.0 if k == name else 0.0) for k in names}
            val, dv = jvp(x, t)
            assert np.all(np.isfinite(val)) and np.all(np.isfinite(dv)), (name, v)
    # rough white diffuse with retro-reflection: albedo > 1 at grazing incidence
    q = m.params_from({"base_color": 1.0, "roughness": 1.0, "specular": 0.0})
    a = albedos(m, [(q, np.radians(85.0), 1.0)])[0]
    assert a > 1.0
