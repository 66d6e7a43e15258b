"""Microfacet models: the fitted `cook-torrance`, `ggx`, `beckmann` (docs/models.md) and the composable
`microfacet` family (NDF × shadowing × Fresnel).

Microfacet BRDF (Walter et al. 2007, Eq. 20): f = D(h) G(wi, wo) F(h·wi) / (4 cos θi cos θo), h the half vector.

- `cook-torrance` (Cook & Torrance 1982, 'A reflectance model for computer graphics', ToG 1(1), as in Ngan et
  al. 2005): kd/π + ks D_Beckmann(m) G_vgroove F(f0, h·wi) / (π cos θi cos θo) — note π, not 4, in the
  denominator (the original paper's convention), so its albedo can exceed 1 (not energy conserving).
- `ggx`, `beckmann`: kd/π + ks D G2 F(f0, h·wi) / (4 cos θi cos θo), G2 = 1/(1 + Λ(wi) + Λ(wo)) (height-
  correlated Smith, Heitz 2014, Eq. 99), Schlick F; energy conserving (albedo ≤ 1 with f0 = 1, ks ≤ 1).
- `microfacet` family: `make_microfacet(ndf, shadowing, fresnel)`, eval D G F / (4 cos θi cos θo) · ks,
  no diffuse term; registered by name `microfacet:NDF:SHADOWING:FRESNEL` (the default combination
  ggx / smith-correlated / schlick is also registered as `microfacet`).
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.geometry import dot, half_vector
from brdffit.models.base import KS, Model, linear_model, roughness_of, roughness_of_exponent
from brdffit.models.param import Param
from brdffit.models.registry import REGISTRY, UnknownModelError, register, register_family
from brdffit.models.space import FitSpace
from brdffit.terms import fresnel as fr
from brdffit.terms import ndf as nd
from brdffit.terms import ndf_after_ngan as nd_after
from brdffit.terms import shadowing as sh


def _rgb(x):
    return jnp.broadcast_to(x[..., None], x.shape + (3,))


def shading_frame(wi, wo):
    """(mask, cos θi, cos θo, h, h·wi) with safe stand-ins (cos = 1, h = +z) where the pair is masked."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    h = jnp.where(m[..., None], half_vector(wi, wo), jnp.array([0.0, 0.0, 1.0]))
    hwi = jnp.where(m, jnp.clip(dot(h, wi), 0.0, 1.0), 1.0)
    return m, jnp.where(m, ci, 1.0), jnp.where(m, co, 1.0), h, hwi


F0 = Param("f0", 0.0, 1.0, 0.5, doc="Schlick reflectance at normal incidence")
ALPHA = Param("alpha", 0.001, 1.5, 0.2, doc="microfacet roughness α (GGX/Beckmann width)")


# --------------------------------------------------------------------------------------- fitted models


def cook_torrance_lobe(p, wi, wo):
    """D_Beckmann(m) · G_vgroove · F(f0, h·wi) / (π cos θi cos θo) (Cook & Torrance 1982 as in Ngan et al.
    2005 / docs/models.md; Beckmann D, Walter et al. 2007 Eq. 25; V-groove G; Schlick 1994 F)."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    d = nd.d_beckmann(h[..., 2], p["m"])
    g = sh.g_vgroove(wi, wo, h)
    v = d * g * fr.schlick(p["f0"], hwi) / (jnp.pi * ci * co)
    return _rgb(jnp.where(m, v, 0.0))


COOK_TORRANCE = register(
    linear_model(
        "cook-torrance",
        (Param("m", 0.001, 1.5, 0.2, doc="Beckmann RMS slope"), F0),
        cook_torrance_lobe,
        "Cook-Torrance 1982: kd/π + ks D_Beckmann G_vgroove F(f0, h·wi)/(π cosθi cosθo).",
        sampling_roughness=roughness_of("m"),
        identifiable=(("m", 0.05, 0.6), ("f0", 0.02, 0.9)),
        counterparts=(("mirror", "lafortune"),),
        fitted=True,
    )
)


def _smith_lobe(d_fn, lam_fn):
    def lobe(p, wi, wo):
        m, ci, co, h, hwi = shading_frame(wi, wo)
        a = p["alpha"]
        g = sh.g2_height_correlated(lam_fn(ci, a), lam_fn(co, a))
        v = d_fn(h[..., 2], a) * g * fr.schlick(p["f0"], hwi) / (4.0 * ci * co)
        return _rgb(jnp.where(m, v, 0.0))

    return lobe


ggx_lobe = _smith_lobe(nd.d_ggx, nd.lambda_ggx)
ggx_lobe.__doc__ = """D_GGX(α) G2 F(f0, h·wi) / (4 cos θi cos θo), G2 = 1/(1 + Λ_GGX(wi) + Λ_GGX(wo))
(Walter et al. 2007 Eqs. 33–34; Heitz 2014 Eq. 99; Schlick F)."""
beckmann_lobe = _smith_lobe(nd.d_beckmann, nd.lambda_beckmann)
beckmann_lobe.__doc__ = """D_Beckmann(α) G2 F(f0, h·wi) / (4 cos θi cos θo), G2 = 1/(1 + Λ(wi) + Λ(wo)) with the
exact Beckmann Λ (Walter et al. 2007 Eqs. 25, 27; Heitz 2014 Eq. 99; Schlick F)."""

GGX = register(
    linear_model(
        "ggx",
        (ALPHA, F0),
        ggx_lobe,
        "GGX (Walter et al. 2007): kd/π + ks D_GGX G2 F(f0, h·wi)/(4 cosθi cosθo), height-correlated Smith G2.",
        energy_conserving=True,
        sampling_roughness=roughness_of("alpha"),
        identifiable=(("alpha", 0.03, 0.6), ("f0", 0.02, 0.9)),
        furnace_params=(("f0", 1.0),),
        fitted=True,
    )
)
BECKMANN = register(
    linear_model(
        "beckmann",
        (ALPHA, F0),
        beckmann_lobe,
        "Beckmann microfacet: kd/π + ks D_Beckmann G2 F(f0, h·wi)/(4 cosθi cosθo), exact Smith Λ, correlated G2.",
        energy_conserving=True,
        sampling_roughness=roughness_of("alpha"),
        identifiable=(("alpha", 0.03, 0.6), ("f0", 0.02, 0.9)),
        furnace_params=(("f0", 1.0),),
        fitted=True,
    )
)


def ggx2_lobes(p, wi, wo):
    """Two GGX lobes (α, α2) sharing F0, each D_GGX G2 F(f0, h·wi)/(4 cosθi cosθo): shape (2, ..., 3).
    A two-lobe fit in the spirit of Ngan et al. 2005 §6 (two Cook-Torrance lobes) and Löw et al. 2012."""
    one = ggx_lobe({"alpha": p["alpha"], "f0": p["f0"]}, wi, wo)
    two = ggx_lobe({"alpha": p["alpha2"], "f0": p["f0"]}, wi, wo)
    return jnp.stack([one, two])


def _sharper_lobe_first(p: dict) -> dict:
    """ggx2 is symmetric under swapping (α, ks) with (α2, ks2): report the sharper lobe first (α ≤ α2)."""
    if p["alpha"] <= p["alpha2"]:
        return p
    return {**p, "alpha": p["alpha2"], "alpha2": p["alpha"], "ks": p["ks2"], "ks2": p["ks"]}


GGX2_SHAPE = (ALPHA, Param("alpha2", 0.001, 1.5, 0.4, doc="roughness of the second GGX lobe"), F0)

GGX2 = register(
    linear_model(
        "ggx2",
        GGX2_SHAPE,
        ggx2_lobes,
        "two GGX lobes sharing F0: kd/π + ks·GGX(α) + ks2·GGX(α2); the fitter reports α ≤ α2.",
        lobe_albedos=(KS, Param("ks2", 0.0, float("inf"), 0.05, rgb=True, doc="second lobe scale")),
        energy_conserving=False,
        fitted=False,
        space=FitSpace(
            GGX2_SHAPE,
            canonical=_sharper_lobe_first,
            identifiable=(("alpha", 0.03, 0.12), ("alpha2", 0.3, 0.6), ("f0", 0.02, 0.9)),
        ),
        sampling_roughness=roughness_of("alpha"),
        counterparts=(("one-lobe", "ggx"),),
        tags=("report",),
    )
)


# ---------------------------------------------------------------------------------- composable family

NDF_CHOICES = ("phong", "beckmann", "ggx", "gtr", "student-t")
SHADOWING_CHOICES = ("implicit", "cook-torrance", "kelemen", "smith-separable", "smith-correlated")
FRESNEL_CHOICES = ("none", "schlick", "dielectric", "conductor")
DEFAULT = ("ggx", "smith-correlated", "schlick")

_NDF_PARAMS = {
    "phong": (Param("n", 0.5, 1e6, 50.0, doc="Phong exponent of the distribution"),),
    "beckmann": (ALPHA,),
    "ggx": (ALPHA,),
    "gtr": (ALPHA, Param("gamma", 0.5, 10.0, 2.0, doc="GTR tail exponent γ (1: Berry/GTR1, 2: GGX)")),
    # Ribardière et al. 2017 (brdffit.terms.ndf_after_ngan.d_student_t, exact Λ); see brdffit.models.student_t
    "student-t": (ALPHA, Param("gamma", 1.51, 40.0, 2.0, doc="Student-t tail γ (> 3/2; 2: GGX)")),
}
_FRESNEL_PARAMS = {
    "none": (),
    "schlick": (Param("f0", 0.0, 1.0, 0.04, rgb=True, doc="Schlick reflectance at normal incidence"),),
    "dielectric": (Param("eta", 1.0, 5.0, 1.5, doc="relative index of refraction η_t/η_i"),),
    "conductor": (
        Param("eta", 0.01, 10.0, 0.2, rgb=True, doc="real part of the complex index η + ik"),
        Param("k", 0.0, 20.0, 3.0, rgb=True, doc="imaginary part (extinction) of the complex index"),
    ),
}
# the distributions of `brdffit.terms.ndf` and `brdffit.terms.ndf_after_ngan` (D, Λ) and their param names
ALL_NDFS = {**nd.NDFS, **nd_after.NDFS}
ALL_NDF_PARAMS = {**nd.NDF_PARAMS, **nd_after.NDF_PARAMS}
KS_SCALE = Param("ks", 0.0, float("inf"), 1.0, rgb=True, doc="specular scale")


def microfacet_name(ndf="ggx", shadowing="smith-correlated", fresnel="schlick") -> str:
    return f"microfacet:{ndf}:{shadowing}:{fresnel}"


def _check(kind, value, choices):
    if value not in choices:
        raise UnknownModelError(f"unknown microfacet {kind} {value!r}; valid: {', '.join(choices)}")


def make_microfacet(ndf="ggx", shadowing="smith-correlated", fresnel="schlick", name=None) -> Model:
    """A microfacet BRDF f = ks · D(h) G(wi, wo) F(h·wi) / (4 cos θi cos θo) (Walter et al. 2007, Eq. 20),
    no diffuse term, zero below the horizon.

    ndf ∈ {phong, beckmann, ggx, gtr, student-t} (`brdffit.terms.ndf`, `brdffit.terms.ndf_after_ngan`; params `n` |
    `alpha` | `alpha`, `gamma` | `alpha`, `gamma`);
    shadowing ∈ {implicit (cos θi cos θo), cook-torrance (V-groove), kelemen, smith-separable
    (G1(wi) G1(wo)), smith-correlated (1/(1 + Λi + Λo))} (`brdffit.terms.shadowing`);
    fresnel ∈ {none (1), schlick (RGB `f0`), dielectric (scalar `eta`, exact), conductor (RGB `eta`, `k`)}
    (`brdffit.terms.fresnel`), evaluated at h·wi. Plus an RGB `ks` scale.

    energy_conserving (albedo ≤ 1 for ks ≤ 1 with F = 1) is set for the Smith shadowing forms with the
    Beckmann, GGX, GTR and Student-t distributions, whose Λ is exact (numerical for GTR): then G2 ≤ G1(wi) and
    ∫ D G1(wi) ⟨wi·m⟩ dm = cos θi bound the albedo by 1. With Phong the Λ is an approximation (Beckmann Λ at
    α = √(2/(n+2))) and the other G forms are not bounded by G1, so no promise is made.

    The default name is `microfacet:NDF:SHADOWING:FRESNEL`. reciprocal=True for every combination (the
    Fresnel term depends on h·wi = h·wo only).
    """
    _check("ndf", ndf, NDF_CHOICES)
    _check("shadowing", shadowing, SHADOWING_CHOICES)
    _check("fresnel", fresnel, FRESNEL_CHOICES)
    d_fn, lam_fn = ALL_NDFS[ndf]
    shape_names = ALL_NDF_PARAMS[ndf]
    params = _NDF_PARAMS[ndf] + _FRESNEL_PARAMS[fresnel] + (KS_SCALE,)

    def eval_fn(p, wi, wo):
        m, ci, co, h, hwi = shading_frame(wi, wo)
        shape = tuple(p[k] for k in shape_names)
        d = d_fn(h[..., 2], *shape)
        if shadowing == "implicit":
            g_over = jnp.full(ci.shape, 0.25)  # G/(4 ci co) with G = ci co
        else:
            if shadowing == "cook-torrance":
                g = sh.g_vgroove(wi, wo, h)
            elif shadowing == "kelemen":
                g = sh.g_kelemen(wi, wo, h)
            else:
                lam_i, lam_o = lam_fn(ci, *shape), lam_fn(co, *shape)
                g2 = sh.g2_separable if shadowing == "smith-separable" else sh.g2_height_correlated
                g = g2(lam_i, lam_o)
            g_over = g / (4.0 * ci * co)
        v = _rgb(jnp.where(m, d * g_over, 0.0))
        if fresnel == "schlick":
            f = fr.schlick(p["f0"], hwi[..., None])
        elif fresnel == "dielectric":
            f = _rgb(fr.dielectric(hwi, p["eta"]))
        elif fresnel == "conductor":
            f = fr.conductor(hwi[..., None], p["eta"], p["k"])
        else:
            f = 1.0
        return jnp.where(m[..., None], v * f * p["ks"], 0.0)

    ec = shadowing.startswith("smith") and ndf in ("beckmann", "ggx", "gtr", "student-t")
    return Model(
        name=name or microfacet_name(ndf, shadowing, fresnel),
        params=params,
        eval_fn=eval_fn,
        summary=(f"microfacet: ks D_{ndf} G_{shadowing} F_{fresnel}/(4 cosθi cosθo), no diffuse term"),
        reciprocal=True,
        energy_conserving=ec,
        fitted=False,
        tags=("microfacet", ndf, shadowing, fresnel),
        sampling_roughness=roughness_of_exponent() if ndf == "phong" else roughness_of("alpha"),
        furnace_params=(("ks", 1.0),) + ((("f0", 1.0),) if fresnel == "schlick" else ()),
    )


MICROFACET = register(make_microfacet(*DEFAULT, name="microfacet"))


def parse_microfacet_name(name: str) -> tuple[str, str, str]:
    """'microfacet[:NDF[:SHADOWING[:FRESNEL]]]' -> (ndf, shadowing, fresnel); omitted parts take the default
    (ggx, smith-correlated, schlick); an empty part also means the default."""
    parts = name.split(":")
    if parts[0] != "microfacet" or len(parts) > 4:
        raise UnknownModelError(
            f"unknown model {name!r}; valid: microfacet:NDF:SHADOWING:FRESNEL with "
            f"NDF in {{{', '.join(NDF_CHOICES)}}}, SHADOWING in {{{', '.join(SHADOWING_CHOICES)}}}, "
            f"FRESNEL in {{{', '.join(FRESNEL_CHOICES)}}}"
        )
    out = list(DEFAULT)
    for i, part in enumerate(parts[1:]):
        if part:
            out[i] = part.strip().lower()
    _check("ndf", out[0], NDF_CHOICES)
    _check("shadowing", out[1], SHADOWING_CHOICES)
    _check("fresnel", out[2], FRESNEL_CHOICES)
    return tuple(out)


def microfacet_from_name(name: str) -> Model:
    """The model for 'microfacet:NDF:SHADOWING:FRESNEL' (parts may be omitted, see `parse_microfacet_name`),
    registered under its canonical full name on first request; 'microfacet' alone is the registered default.
    Raises UnknownModelError (listing the valid parts) for an unknown part."""
    if name == "microfacet":
        return REGISTRY["microfacet"]
    canonical = microfacet_name(*parse_microfacet_name(name))
    if canonical not in REGISTRY:
        register(make_microfacet(*parse_microfacet_name(name)))
    return REGISTRY[canonical]


register_family("microfacet", microfacet_from_name)
