"""brdffit against Mitsuba 3 (`scalar_rgb`), the reference BSDF implementations.

Mitsuba's `bsdf.eval(ctx, si, wo)` returns f·cos θo (with wi = si.wi in the local frame); we divide by
cos θo. Mitsuba computes in float32, so the directions are rounded to float32 once and both sides see the same
vectors; values below 1e-6 of the largest in a configuration are skipped (float32 noise only there).
"""

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba", reason="mitsuba 3 is not importable: Mitsuba reference comparisons skipped")
try:
    mi.set_variant("scalar_rgb")
except Exception as exc:  # pragma: no cover - depends on the mitsuba build
    pytest.skip(
        f"mitsuba has no scalar_rgb variant ({exc}): Mitsuba reference comparisons skipped", allow_module_level=True
    )

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from helpers import lobe_pairs, mitsuba_f  # noqa: E402

import brdffit  # noqa: E402,F401
import brdffit.models.classic  # noqa: E402,F401
import brdffit.models.disney as disney  # noqa: E402
import brdffit.models.microfacet as mf  # noqa: E402
from brdffit.models import REGISTRY  # noqa: E402
from brdffit.terms import fresnel  # noqa: E402

N_PAIRS = 1000


def _rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def _compare(ours, ref, rtol):
    big = ref > 1e-6 * ref.max()
    assert big.sum() >= 0.3 * big.size  # (mostly) the lobe-sampled half
    rel = np.abs(ours[big] - ref[big]) / ref[big]
    assert rel.max() <= rtol, f"max relative error {rel.max():.3g} > {rtol}"
    return rel


def test_diffuse():
    kd = np.array([0.8, 0.35, 0.05])
    wi, wo = lobe_pairs(N_PAIRS, 1)
    ref = mitsuba_f(mi.load_dict({"type": "diffuse", "reflectance": _rgb(kd)}), wi, wo)
    m = REGISTRY["lambert"]
    ours = np.asarray(m.eval(m.params_from({"kd": kd}), jnp.asarray(wi), jnp.asarray(wo)))
    _compare(ours, ref, 1e-6)


# (η, k) RGB pairs: gold-, copper-, aluminium-like, and a weak absorber
ETA_K = [
    ((0.143, 0.374, 1.442), (3.983, 2.385, 1.603)),
    ((0.200, 0.924, 1.102), (3.912, 2.452, 2.142)),
    ((1.657, 0.880, 0.521), (9.224, 6.270, 4.837)),
    ((1.5, 1.8, 2.2), (0.1, 0.5, 1.0)),
]
ALPHAS = (0.05, 0.2, 0.6)
# Mitsuba approximates Beckmann's G1 by Walter et al. 2007's rational function (< 0.35% relative error per
# G1), so the separable G2 = G1(wi) G1(wo) can differ by up to ~0.7% from the exact one: 5e-3 is not reachable
# on every pair (we see 0.59%). The exact-vs-approximate gap is therefore bounded at 7e-3, and the rest of the
# model is checked at 1e-4 by swapping in Mitsuba's G1 (`_beckmann_g1_walter`).
RTOL = {"ggx": 1e-4, "beckmann": 7e-3}


def _beckmann_g1_walter(w, alpha):
    """Walter et al. 2007, Eq. 27's rational approximation as used by Mitsuba's MicrofacetDistribution."""
    c = w[:, 2]
    a = c / (alpha * np.sqrt(np.maximum(1e-300, 1 - c**2)))
    return np.where(a >= 1.6, 1.0, (3.535 * a + 2.181 * a**2) / (1 + 2.276 * a + 2.577 * a**2))


def _g2_ratio(dist, wi, wo, alpha):
    """Mitsuba's G2 over ours (1 for GGX, whose G1 Mitsuba evaluates exactly)."""
    if dist == "ggx":
        return np.ones((len(wi), 1))
    from brdffit.terms.ndf import lambda_beckmann

    ours = 1 / (1 + np.asarray(lambda_beckmann(wi[:, 2], alpha))) / (1 + np.asarray(lambda_beckmann(wo[:, 2], alpha)))
    return (_beckmann_g1_walter(wi, alpha) * _beckmann_g1_walter(wo, alpha) / ours)[:, None]


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
def test_roughconductor(dist):
    model = mf.make_microfacet(dist, "smith-separable", "conductor")
    ev = jax.jit(model.eval)
    worst = 0.0
    for ia, alpha in enumerate(ALPHAS):
        for ie, (eta, k) in enumerate(ETA_K):
            wi, wo = lobe_pairs(N_PAIRS, 100 + 10 * ia + ie, alpha)
            bsdf = mi.load_dict(
                {
                    "type": "roughconductor",
                    "distribution": dist,
                    "alpha": alpha,
                    "eta": _rgb(eta),
                    "k": _rgb(k),
                    "sample_visible": True,  # irrelevant to eval
                }
            )
            ref = mitsuba_f(bsdf, wi, wo)
            p = model.params_from({"alpha": alpha, "eta": eta, "k": k, "ks": 1.0})
            ours = np.asarray(ev(p, jnp.asarray(wi), jnp.asarray(wo)))
            worst = max(worst, _compare(ours, ref, RTOL[dist]).max())
            # with Mitsuba's G1 swapped in, everything else agrees to float32 level
            _compare(ours * _g2_ratio(dist, wi, wo, alpha), ref, 1e-4)
    if dist == "ggx":
        assert worst < 2e-5  # float32 level, well inside 1e-4
    else:
        assert worst > 1e-3  # the G1 approximation is visible: the comparison is not vacuous


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
def test_roughplastic_specular_only(dist):
    """`roughplastic` with diffuse_reflectance = 0 is exactly a microfacet lobe with the exact dielectric
    Fresnel at h·wi (int_ior/ext_ior = 1.5), separable Smith G, no diffuse: our
    make_microfacet(dist, 'smith-separable', 'dielectric')."""
    model = mf.make_microfacet(dist, "smith-separable", "dielectric")
    ev = jax.jit(model.eval)
    for ia, alpha in enumerate(ALPHAS):
        wi, wo = lobe_pairs(N_PAIRS // 2, 300 + ia, alpha)
        bsdf = mi.load_dict(
            {
                "type": "roughplastic",
                "distribution": dist,
                "alpha": alpha,
                "int_ior": 1.5,
                "ext_ior": 1.0,
                "diffuse_reflectance": _rgb([0.0, 0.0, 0.0]),
            }
        )
        ref = mitsuba_f(bsdf, wi, wo)
        ours = np.asarray(
            ev(model.params_from({"alpha": alpha, "eta": 1.5, "ks": 1.0}), jnp.asarray(wi), jnp.asarray(wo))
        )
        _compare(ours, ref, RTOL[dist])
        _compare(ours * _g2_ratio(dist, wi, wo, alpha), ref, 1e-4)


def test_fresnel_dielectric_and_conductor():
    cos = np.linspace(-1.0, 1.0, 401).astype(np.float32).astype(np.float64)
    for eta in (1.33, 1.5, 2.4):
        ref = np.array([mi.fresnel(float(c), eta)[0] for c in cos])
        ours = np.asarray(fresnel.dielectric(cos, eta))
        np.testing.assert_allclose(ours, ref, atol=1e-5)  # float32 (steep near the critical angle)
        assert np.median(np.abs(ours - ref)) < 1e-7
    cos = np.linspace(0.0, 1.0, 201).astype(np.float32).astype(np.float64)
    for eta, k in ((0.143, 3.983), (1.657, 9.224), (1.5, 0.0), (0.5, 0.3)):
        ref = np.array([mi.fresnel_conductor(float(c), mi.Complex2f(eta, k)) for c in cos])
        ours = np.asarray(fresnel.conductor(cos, eta, k))
        np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-6)


def _principled(**kw):
    d = {"type": "principled"}
    for k, v in kw.items():
        d[k] = _rgb(v) if k == "base_color" else float(v)
    return mi.load_dict(d)


def _disney_terms(p, wi, wo, terms):
    m = REGISTRY["disney"]
    c = disney.disney_components(m.params_from(p), jnp.asarray(wi), jnp.asarray(wo))
    return sum(np.asarray(c[t]) for t in terms)


@pytest.mark.parametrize("roughness", [0.2, 0.5, 0.9])
def test_principled_where_it_coincides(roughness):
    """Mitsuba's `principled` (isotropic, spec_trans = 0) coincides with our `disney` (Burley 2012) for:

    1. metallic = 1, clearcoat = 0: both are D_GGX(α) G1(wi) G1(wo) Schlick(base_color, h·wi)/(4 cos θi cos θo),
       α = max(0.001, roughness²), separable Smith G (sheen and diffuse are weighted by 1 − metallic = 0);
    2. metallic = 0, specular = 0 (Mitsuba: η = 1, so its dielectric lobe vanishes), spec_tint = 0,
       sheen_tint = 0, clearcoat = 0: the retro-reflective diffuse blended with the subsurface term (Mitsuba's
       `flatness` = our `subsurface`) plus the untinted sheen equal our 'diffuse' + 'sheen' components (our
       specular component, Schlick with F0 = 0, is left out: Mitsuba has no such lobe at specular = 0);
    3. the clearcoat lobe (base_color = 0, metallic = 0, specular = 0): Mitsuba's equals ours TIMES
       4 cos θi cos θo — it omits the 1/(4 cos θi cos θo) of the microfacet BRDF (Burley's reference shader
       folds it into smithG_GGX); ours follows Burley.
    """
    wi, wo = lobe_pairs(N_PAIRS // 2, 500 + int(10 * roughness), roughness**2)
    base = [0.8, 0.45, 0.1]
    ref = mitsuba_f(_principled(base_color=base, metallic=1.0, roughness=roughness), wi, wo)
    m = REGISTRY["disney"]
    ours = np.asarray(m.eval(m.params_from({"base_color": base, "metallic": 1.0, "roughness": roughness}), wi, wo))
    _compare(ours, ref, 1e-4)

    for sub, sheen in ((0.0, 0.0), (0.6, 0.8)):
        kw = dict(base_color=base, metallic=0.0, specular=0.0, spec_tint=0.0, roughness=roughness)
        ref = mitsuba_f(_principled(**kw, flatness=sub, sheen=sheen, sheen_tint=0.0), wi, wo)
        p = {"base_color": base, "roughness": roughness, "subsurface": sub, "sheen": sheen, "sheen_tint": 0.0}
        _compare(_disney_terms(p, wi, wo, ("diffuse", "sheen")), ref, 1e-4)

    for gloss in (0.0, 0.6, 1.0):
        ref = mitsuba_f(
            _principled(base_color=[0, 0, 0], metallic=0.0, specular=0.0, clearcoat=1.0, clearcoat_gloss=gloss), wi, wo
        )
        ours = _disney_terms(
            {"base_color": [0, 0, 0], "clearcoat": 1.0, "clearcoat_gloss": gloss}, wi, wo, ("clearcoat",)
        )
        big = ref > 1e-6 * ref.max()
        assert np.max(np.abs(ours[big] / ref[big] - 1)) > 0.1  # really different as they stand
        # gloss = 1 is α = 0.001: Mitsuba's float32 GTR1 denominator 1 + (α² − 1) cos²θh cancels near the peak
        _compare(ours * (4 * wi[:, 2] * wo[:, 2])[:, None], ref, 2e-4 if gloss < 1 else 1e-2)


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
def test_anisotropic_roughconductor(dist):
    """Mitsuba's anisotropic roughconductor (alpha_u along the tangent x, alpha_v along y) is D(h; αu, αv)
    G1(wi) G1(wo) F_conductor(η, k, h·wi) / (4 cos θi cos θo) with the anisotropic D and exact Λ of
    brdffit.terms.ndf_aniso (GGX to float32 level; Beckmann up to Mitsuba's rational G1 at the projected α)."""
    from brdffit.terms import ndf_aniso as na

    d_fn, lam_fn = {"ggx": (na.d_ggx_aniso, na.lambda_ggx_aniso),
                    "beckmann": (na.d_beckmann_aniso, na.lambda_beckmann_aniso)}[dist]
    eta, k = ETA_K[0]
    for ia, (au, av) in enumerate(((0.05, 0.3), (0.4, 0.1))):
        wi, wo = lobe_pairs(N_PAIRS, 400 + ia, min(au, av))
        bsdf = mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha_u": au, "alpha_v": av,
                             "eta": _rgb(eta), "k": _rgb(k)})
        ref = mitsuba_f(bsdf, wi, wo)
        h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
        g1 = lambda w, au=au, av=av: 1 / (1 + np.asarray(lam_fn(jnp.asarray(w), au, av)))  # noqa: E731
        f = np.stack([np.asarray(fresnel.conductor(jnp.asarray(np.sum(h * wi, -1)), e, kk))
                      for e, kk in zip(eta, k, strict=True)], -1)
        d = np.asarray(d_fn(jnp.asarray(h), au, av))
        ours = (d * g1(wi) * g1(wo) / (4 * wi[:, 2] * wo[:, 2]))[:, None] * f
        if dist == "beckmann":  # Mitsuba's rational G1 at the projected roughness α(ω) (Heitz 2014, Eq. 80)
            proj = lambda w, au=au, av=av: np.sqrt((w[:, 0] ** 2 * au**2 + w[:, 1] ** 2 * av**2)  # noqa: E731
                                                   / (1 - w[:, 2] ** 2))
            ratio = (_beckmann_g1_walter(wi, proj(wi)) * _beckmann_g1_walter(wo, proj(wo))) / (g1(wi) * g1(wo))
            _compare(ours, ref, RTOL["beckmann"])
            ours = ours * ratio[:, None]
        _compare(ours, ref, 1e-4)
