"""Löw et al. 2012 models (brdffit/models/low.py), the Cook-Torrance Fresnel form and the ABC distribution:
independent numpy transcriptions of the maths (docs/models.md, "Models after Ngan"; BBM include/bsdfmodel/
lowsmooth.h, lowmicrofacet.h, low.h, include/ndf/low.h), their albedo counter-examples, and the published fits
(low_*_E1.fit, low_*_E2.fit) parsed, mapped and scored on an NBRDF. Reciprocity, horizon, finite values and
derivatives at the bounds, the white furnace and recovery run for them as for every registered model
(tests/test_registry.py)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import albedos, random_pairs
from scipy.integrate import quad

from brdffit import metrics
from brdffit.data.published import LOW_CLASSES, fit_metric, load_published, parse_fit_file, parse_fit_text
from brdffit.errors import DataError
from brdffit.measure import measurement_set
from brdffit.models import get_model
from brdffit.terms import fresnel, ndf

LOW = ("low-smooth", "low-microfacet", "low-cook-torrance", "low-ashikhmin-shirley")


# ------------------------------------------------------------------- numpy transcriptions of the maths


def np_cook(eta, c):
    """Cook & Torrance 1982 Fresnel: g = √(η² + c² − 1), F = ½ ((g−c)/(g+c))² (1 + ((c(g+c)−1)/(c(g−c)+1))²)."""
    g = np.sqrt(np.maximum(eta**2 + c**2 - 1.0, 0.0))
    a = (g - c) / (g + c)
    b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return 0.5 * a**2 * (1.0 + b**2)


def _geometry(wi, wo):
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    return wi[..., 2], wo[..., 2], h, np.sum(h * wi, axis=-1)


def _sin2(h):
    """sin²θh = h_x² + h_y² (the well-conditioned form near the peak; 1 − cos²θh cancels there)."""
    return h[..., 0] ** 2 + h[..., 1] ** 2


def _vgroove(ci, co, h, hwi):
    hwo = hwi  # h·wo = h·wi for the half vector
    return np.minimum(1.0, np.minimum(2 * h[..., 2] * ci / hwi, 2 * h[..., 2] * co / hwo))


def ref_low_smooth(p, wi, wo):
    """A (1 + B ‖Ip + Op‖²)^(−C) F(η, √(1 − ‖Ip − Op‖²/4)), Ip, Op the tangent-plane parts."""
    ip, op = wi[..., :2], wo[..., :2]
    dp2 = np.sum((ip + op) ** 2, axis=-1)
    cos_d = np.sqrt(np.maximum(0.0, 1.0 - 0.25 * np.sum((ip - op) ** 2, axis=-1)))
    return (1.0 + p["B"] * dp2) ** (-p["C"]) * np_cook(p["eta"], cos_d)


def ref_low_microfacet(p, wi, wo):
    """(1 + B(1 − cos θh))^(−C) G_vgroove F(η, h·wi) / (π cos θi cos θo)."""
    ci, co, h, hwi = _geometry(wi, wo)
    s = (1.0 + p["B"] * _sin2(h) / (1.0 + h[..., 2])) ** (-p["C"])  # 1 − cos θh = sin²θh/(1 + cos θh)
    return s * _vgroove(ci, co, h, hwi) * np_cook(p["eta"], hwi) / (np.pi * ci * co)


def ref_low_cook_torrance(p, wi, wo):
    """exp(−tan²θh/m²)/(m² cos⁴θh) G_vgroove F(η, h·wi) / (π cos θi cos θo) (Cook & Torrance 1982)."""
    ci, co, h, hwi = _geometry(wi, wo)
    c2 = h[..., 2] ** 2
    m2 = p["m"] ** 2
    d = np.exp(-_sin2(h) / c2 / m2) / (m2 * c2 * c2)  # tan²θh = sin²θh/cos²θh
    return d * _vgroove(ci, co, h, hwi) * np_cook(p["eta"], hwi) / (np.pi * ci * co)


def ref_low_ashikhmin_shirley(p, wi, wo):
    """(n + 1)/(8π) cos^n θh F(η, h·wi) / ((h·wi) max(cos θi, cos θo)) (Ashikhmin & Shirley 2000)."""
    ci, co, h, hwi = _geometry(wi, wo)
    n = p["n"]
    hz = h[..., 2]
    cos_n = np.where(hz**2 >= 0.5, (1.0 - _sin2(h)) ** (n / 2), hz**n)  # cos^n θh, from the accurate side
    return (n + 1) / (8 * np.pi) * cos_n * np_cook(p["eta"], hwi) / (hwi * np.maximum(ci, co))


REF = {
    "low-smooth": ref_low_smooth,
    "low-microfacet": ref_low_microfacet,
    "low-cook-torrance": ref_low_cook_torrance,
    "low-ashikhmin-shirley": ref_low_ashikhmin_shirley,
}


def ref_model(name, p, wi, wo):
    """kd/π + a · lobe (a = A or ks), 0 unless both directions are above the horizon."""
    a = p["A"] if "A" in p else p["ks"]
    up = (wi[..., 2] > 0) & (wo[..., 2] > 0)
    with np.errstate(all="ignore"):
        lobe = np.where(up, REF[name](p, wi, wo), 0.0)
    return np.where(up[..., None], p["kd"] / np.pi + a * lobe[..., None], 0.0)


def draw(model, rng):
    """Random params within the bounds: log-uniform where the range is wide, albedos in [0, 2)."""
    p = {}
    for q in model.params:
        if not np.isfinite(q.upper):
            p[q.name] = rng.uniform(0.0, 2.0, q.shape)
        elif q.lower > 0 and q.upper / q.lower > 50:
            p[q.name] = float(np.exp(rng.uniform(np.log(q.lower), np.log(q.upper))))
        else:
            p[q.name] = float(rng.uniform(q.lower, q.upper))
    return p


def _jnp(p):
    return {k: jnp.asarray(v, dtype=jnp.float64) for k, v in p.items()}


# ------------------------------------------------------------------------------------------ formulas


@pytest.mark.parametrize("name", LOW)
def test_matches_numpy_transcription(name):
    """≥ 2000 random direction pairs (grazing, mirror and retro pairs included) × 12 random params: the lobe
    and the full model agree with the numpy transcription to 1e-10 relative."""
    model = get_model(name)
    wi, wo = random_pairs(2500, seed=3)
    rng = np.random.default_rng(7)
    lobe = jax.jit(model.lobe)
    ev = jax.jit(model.eval)
    for _ in range(12):
        p = draw(model, rng)
        ours = np.asarray(lobe(_jnp(p), jnp.asarray(wi), jnp.asarray(wo)))
        assert ours.shape == (2500, 3)
        np.testing.assert_allclose(ours[:, 0], REF[name](p, wi, wo), rtol=1e-10, atol=1e-300, err_msg=str(p))
        assert np.all(ours == ours[:, :1])  # one shape for the three channels
        full = np.asarray(ev(_jnp(p), jnp.asarray(wi), jnp.asarray(wo)))
        np.testing.assert_allclose(full, ref_model(name, p, wi, wo), rtol=1e-10, atol=1e-300)
        assert np.all(np.isfinite(full)) and np.all(full >= 0)


def test_param_names_and_bounds():
    expected = {
        "low-smooth": ("kd", "A", "B", "C", "eta"),
        "low-microfacet": ("kd", "A", "B", "C", "eta"),
        "low-cook-torrance": ("kd", "ks", "m", "eta"),
        "low-ashikhmin-shirley": ("kd", "ks", "n", "eta"),
    }
    for name, names in expected.items():
        model = get_model(name)
        assert model.param_names == names and not model.fitted and model.reciprocal
        assert [q.name for q in model.lobe_albedos] == [names[1]] and model.param(names[1]).rgb
        assert not model.rgb_lobe and all(not q.rgb for q in model.shape_params)
    assert [get_model(n).energy_conserving for n in LOW] == [False, False, False, True]


def test_cook_fresnel_is_the_exact_dielectric():
    c = np.linspace(0.0, 1.0, 201)
    cook, dielectric = jax.jit(fresnel.cook), jax.jit(lambda e, c: fresnel.dielectric(c, e))
    for eta in (1.0, 1.0001, 1.05, 1.5, 2.5, 9.8, 100.0):
        ours = np.asarray(cook(eta, jnp.asarray(c)))
        exact = np.asarray(dielectric(eta, jnp.asarray(c)))
        k = 1 if eta == 1.0 else 0  # η = 1 at c = 0 has no limit (0 along η = 1, 1 along c = 0); cook says 0
        np.testing.assert_allclose(ours[k:], exact[k:], rtol=1e-12, atol=1e-15)
        if eta > 1:
            np.testing.assert_allclose(ours[0], 1.0, rtol=1e-12)  # grazing
        np.testing.assert_allclose(ours[-1], ((eta - 1) / (eta + 1)) ** 2, rtol=1e-12, atol=1e-300)
    # η < 1: total internal reflection past the critical angle (sin θc = η)
    ours = np.asarray(cook(0.7, jnp.asarray(c)))
    tir = np.sqrt(1 - c**2) >= 0.7
    np.testing.assert_allclose(ours[tir], 1.0, rtol=1e-12)
    np.testing.assert_allclose(ours[~tir], np.asarray(dielectric(0.7, jnp.asarray(c)))[~tir], rtol=1e-10)
    # finite tangents at η = 1 and grazing
    g = jax.grad(lambda e, c: jnp.sum(fresnel.cook(e, c)), argnums=(0, 1))(1.0, jnp.asarray([0.0, 1e-9, 0.5, 1.0]))
    assert all(np.all(np.isfinite(np.asarray(x))) for x in g)


# ------------------------------------------------------------------------------------ ABC distribution


def _abc_norm_quad(b, c):
    """2π ∫₀¹ (1 + B(1 − μ))^(−C) μ dμ, with s = ln(1 + B(1 − μ)) (smooth for any B)."""
    L = np.log1p(b)
    return 2 * np.pi * quad(lambda s: np.exp((1 - c) * s) * (1 - np.expm1(s) / b) / b, 0, L, epsrel=1e-13)[0]


@pytest.mark.parametrize(
    ("b", "c"),
    [(1e-3, 0.5), (0.049, 2.0), (0.051, 2.0), (1.0, 1.0), (7.0, 2.0), (100.0, 0.3), (1e6, 1.1), (1e8, 2.6),
     (1e8, 0.01), (50.0, 1.0 + 1e-7), (3.0, 10.0)],
)
def test_abc_normalisation(b, c):
    np.testing.assert_allclose(float(ndf.abc_norm(b, c)), _abc_norm_quad(b, c), rtol=1e-11)
    # d_abc has unit projected area: ∫ D cos θh dω = 1, by quadrature in μ = cos θh
    widths = 10.0 ** np.arange(0, 9) / b  # breakpoints at 1 − 10^k/B resolve the peak (width 1/B in μ)
    points = sorted(1 - widths[widths < 1])
    d_abc = jax.jit(lambda mu: ndf.d_abc(mu, b, c))
    val = quad(lambda mu: 2 * np.pi * float(d_abc(mu)) * mu, 0, 1, points=points or None, limit=500,
               epsrel=1e-10)[0]
    np.testing.assert_allclose(val, 1.0, rtol=1e-7)


def test_abc_shape_and_tangents():
    mu = jnp.asarray([-0.5, 0.0, 1e-9, 0.3, 0.999999, 1.0])
    s = np.asarray(ndf.abc_shape(mu, 1e4, 1.5))
    np.testing.assert_allclose(s[2:], (1 + 1e4 * (1 - np.asarray(mu[2:]))) ** -1.5, rtol=1e-12)
    assert s[0] == 0 and s[1] == 0 and s[-1] == 1.0
    grad = jax.jit(jax.grad(lambda b, c: jnp.sum(ndf.d_abc(mu, b, c)), argnums=(0, 1)))
    for b, c in ((0.05, 1.0), (1.0, 1.0), (1.0, 2.0), (1e8, 0.01), (1e-4, 10.0)):
        g = grad(b, c)
        assert all(np.isfinite(float(x)) for x in g), (b, c, g)
    # the series and closed-form branches meet at B = 0.05
    norm = jax.jit(ndf.abc_norm)
    lo, hi = float(norm(0.05 * (1 - 1e-12), 1.7)), float(norm(0.05, 1.7))
    np.testing.assert_allclose(lo, hi, rtol=1e-12)


# ---------------------------------------------------------------- reciprocity, horizon, AD safety


def test_not_energy_conserving_counterexamples():
    """The models without the promise exceed albedo 1 at unit albedo scale: the Cook-Torrance variant by ~4
    (the 1/π of Cook & Torrance with the unnormalised Beckmann term), the ABC lobes because A is free."""
    cases = [
        ("low-cook-torrance", {"ks": 1.0, "m": 0.05, "eta": 100.0}, 0.0, 0.05, 3.5),
        ("low-smooth", {"A": 1.0, "B": 1.0, "C": 0.01, "eta": 100.0}, 0.0, 1.0, 2.0),
        ("low-microfacet", {"A": 1.0, "B": 1.0, "C": 0.01, "eta": 100.0}, 0.0, 1.0, 1.2),
    ]
    for name, p, t, w, floor in cases:
        model = get_model(name)
        assert not model.energy_conserving
        a = albedos(model, [(model.params_from(dict(p, kd=0.0)), t, w)])[0]
        assert a > floor, (name, a)


# ------------------------------------------------------------------------------------------ recovery

# "recoverable" interiors of the bounds (as in tests/test_fit.py: a lobe narrower than the MERL θh grid, or
# one swamped by the diffuse term, is not identifiable); log-uniform draws for the wide ones
# ---------------------------------------------------------------------------------------- published

LOW_FILES = {
    "low_lowsmooth_E2.fit": ("LowSmooth", "low-smooth", "low-e2"),
    "low_lowmicrofacet_E2.fit": ("LowMicrofacetFit", "low-microfacet", "low-e2"),
    "low_cooktorrance_E1.fit": ("LowCookTorrance", "low-cook-torrance", "ngan"),
    "low_cooktorrance_E2.fit": ("LowCookTorrance", "low-cook-torrance", "low-e2"),
    "low_ashikhminshirley_E1.fit": ("LowAshikhminShirley", "low-ashikhmin-shirley", "ngan"),
    "low_ashikhminshirley_E2.fit": ("LowAshikhminShirley", "low-ashikhmin-shirley", "low-e2"),
}


def test_every_low_entry_maps(published_dir):
    """All 6 × 100 entries map to a registered model, by name, every value inside the model's bounds."""
    from brdffit.data.published import to_registry

    assert sorted(p.name for p in published_dir.glob("low_*.fit")) == sorted(LOW_FILES)
    for fname, (cls, name, metric) in LOW_FILES.items():
        fits = parse_fit_file(published_dir / fname)
        assert len(fits) == 100 and {f.model for f in fits} == {cls}
        model = get_model(name)
        for fit in fits:
            assert fit_metric(fit) == metric
            mapped, params = to_registry(fit)
            assert mapped == name and set(params) == set(model.param_names)
            for q in model.params:
                v = np.asarray(params[q.name], dtype=float)
                assert v.shape == q.shape, (fit.where, q.name)
                assert np.all((v >= q.lower) & (v <= q.upper)), (fit.where, q.name, v)
    assert set(LOW_CLASSES) == {c for c, _, _ in LOW_FILES.values()}


def test_low_values_and_metrics(published_dir):
    pub = load_published(published_dir)
    assert len(pub.by_metric["low-e2"]) == 400
    assert sum(k[1].startswith("low-") for k in pub.by_metric["ngan"]) == 200
    assert not any(f.model.startswith("Low") for f in pub.unmapped)
    smooth = pub.by_metric["low-e2"][("alum-bronze", "low-smooth")]
    assert smooth == {"kd": [0.0096, 0.0113, 0.0085], "A": [164.16745, 120.72614, 86.66543], "B": 16711.814477,
                      "C": 0.663506, "eta": 1.56082}
    as_e1 = pub[("alum-bronze", "low-ashikhmin-shirley")]
    assert as_e1 == {"kd": [0.1062, 0.0815, 0.0556], "ks": [0.2481, 0.18428, 0.22073], "n": 6679.521974,
                     "eta": 1.45359}
    assert pub.sources[("alum-bronze", "low-cook-torrance", "low-e2")].endswith("low_cooktorrance_E2.fit:3")
    assert pub.by_metric["low-e2"][("chrome-steel", "low-microfacet")]["eta"] == 99.99961


def test_low_metric_needs_the_file_name():
    (fit,) = parse_fit_text("m = LowSmooth(A = [1, 1, 1], B = 2, C = 1, eta = 1.5)\n", "fits.fit")
    with pytest.raises(DataError, match=r"fits\.fit:1: LowSmooth .* _E1\.fit"):
        fit_metric(fit)
    (fit,) = parse_fit_text("m = LowSmooth(A = [1, 1, 1], B = 2, C = 1, eta = 1.5)\n", "dir/x_E2.fit")
    assert fit_metric(fit) == "low-e2"


def test_published_fits_score_plausibly_on_an_nbrdf(published_dir, nbrdf_dir):
    """gold-metallic-paint's NBRDF, every Löw fit scored with the metric it was fitted with: finite, well
    below the error of a black BRDF, and lower than with its lobe albedo scaled by π or 1/π (the fits were
    made with exactly these normalisations, π of `lowmicrofacetfit` and Cook-Torrance's 1/π included)."""
    from brdffit.data.nbrdf import nbrdf_material

    pub = load_published(published_dir)
    mset = measurement_set((1, 2, 2))
    data = nbrdf_material(nbrdf_dir / "gold-metallic-paint.h5").sample(mset)
    seen = 0
    for metric, table in pub.by_metric.items():
        if metric is None:  # Bagher's fits: the metric is not stated (test_models_post_ngan scores them)
            continue
        score = metrics.METRICS[metric]
        black = float(score(jnp.zeros_like(data), data, mset))
        for (mat, name), params in table.items():
            if mat != "gold-metallic-paint" or not name.startswith("low-"):
                continue
            model = get_model(name)
            a = model.lobe_albedos[0].name
            errs = []
            ev = jax.jit(model.eval)  # one program for the three scales (eagerly, each op compiles apiece)
            for s in (1.0, np.pi, 1 / np.pi):
                p = model.params_from(dict(params, **{a: [s * x for x in params[a]]}))
                errs.append(float(score(ev(p, mset.wi, mset.wo), data, mset)))
            assert np.isfinite(errs[0]) and errs[0] < 0.4 * black, (name, metric, errs, black)
            assert errs[0] < min(errs[1:]), (name, metric, errs)
            seen += 1
    assert seen == 6
