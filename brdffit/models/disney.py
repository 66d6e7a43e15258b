"""Disney "principled" BRDF (Burley 2012, 'Physically-Based Shading at Disney', SIGGRAPH course notes, §5 and
App. B; the formulas of its reference shader in Disney's BRDF Explorer) — registry name `disney`.

Isotropic only: the `anisotropic` parameter is omitted (α_x = α_y = α). Parameters (all in [0, 1]):
base_color (RGB, linear), metallic, subsurface, specular, specular_tint, roughness, sheen, sheen_tint,
clearcoat, clearcoat_gloss. With θd the angle between wi and h (cos θd = h·wi) and F_S(c) = (1 − c)^5:

- diffuse: (1/π) C · mix(Fd, ss, subsurface) · (1 − metallic), with the retro-reflective Fd =
  (1 + (Fd90 − 1) F_S(cos θi)) (1 + (Fd90 − 1) F_S(cos θo)), Fd90 = 0.5 + 2 roughness cos²θd, and Hanrahan-
  Krueger-like ss = 1.25 (Fss (1/(cos θi + cos θo) − 0.5) + 0.5), Fss likewise with Fss90 = roughness cos²θd;
- sheen: sheen · mix(1, C_tint, sheen_tint) · F_S(cos θd) · (1 − metallic), C_tint = C / lum(C),
  lum = 0.3 R + 0.6 G + 0.1 B (C_tint = 1 where lum = 0);
- specular: D_GTR2(α) G F / (4 cos θi cos θo), α = max(0.001, roughness²), D_GTR2 = GGX, G the separable Smith
  G1(wi) G1(wo) of GGX at the same α (the later revision of the notes; the 2012 text remapped α_G =
  (0.5 + roughness/2)² for G only — not done here), F = mix(C_spec0, 1, F_S(cos θd)), C_spec0 =
  mix(0.08 specular mix(1, C_tint, specular_tint), C, metallic);
- clearcoat: 0.25 clearcoat · D_GTR1(α_c) G F_c / (4 cos θi cos θo), α_c = mix(0.1, 0.001, clearcoat_gloss),
  D_GTR1 = GTR with γ = 1 (App. B), G = separable Smith GGX at α = 0.25, F_c = mix(0.04, 1, F_S(cos θd)).

reciprocal=True (every term is symmetric in wi, wo); not energy conserving (the retro-reflective diffuse alone
gives albedo 1.04 at normal and 1.41 at 85° incidence for base_color 1, roughness 1, specular 0; the lobes are
added, not layered); fitted=False.

Mitsuba 3's `principled` coincides with this model for: metallic = 1 (any base_color, roughness; anisotropic 0,
clearcoat 0); diffuse + subsurface (their `flatness`) + sheen with specular = 0, spec_tint = 0, sheen_tint = 0
(its luminance for the tints differs); its clearcoat lacks the 1/(4 cos θi cos θo) factor (see
tests/test_mitsuba.py).
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.geometry import dot, half_vector
from brdffit.models.base import Model
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.terms import ndf as nd


def _mix(a, b, t):
    return a + (b - a) * t


def _fs(c):
    """Schlick weight (1 − c)^5 for c clamped to [0, 1]."""
    return (1.0 - jnp.clip(c, 0.0, 1.0)) ** 5


def _g1_ggx(c, alpha):
    return 1.0 / (1.0 + nd.lambda_ggx(c, alpha))


def disney_components(p, wi, wo):
    """The four additive terms of the Disney BRDF, each (..., 3) and 0 below the horizon:
    {'diffuse', 'sheen', 'specular', 'clearcoat'} (diffuse and sheen already weighted by 1 − metallic)."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    ci = jnp.where(m, ci, 1.0)
    co = jnp.where(m, co, 1.0)
    h = jnp.where(m[..., None], half_vector(wi, wo), jnp.array([0.0, 0.0, 1.0]))
    cd = jnp.where(m, jnp.clip(dot(h, wi), 0.0, 1.0), 1.0)
    ch = h[..., 2]

    base = p["base_color"]
    metallic, rough = p["metallic"], p["roughness"]
    lum = 0.3 * base[..., 0] + 0.6 * base[..., 1] + 0.1 * base[..., 2]
    tint = jnp.where(lum[..., None] > 0, base / jnp.where(lum > 0, lum, 1.0)[..., None], 1.0)

    fl, fv, fh = _fs(ci), _fs(co), _fs(cd)
    fd90 = 0.5 + 2.0 * cd * cd * rough
    fd = (1.0 + (fd90 - 1.0) * fl) * (1.0 + (fd90 - 1.0) * fv)
    fss90 = cd * cd * rough
    fss = (1.0 + (fss90 - 1.0) * fl) * (1.0 + (fss90 - 1.0) * fv)
    ss = 1.25 * (fss * (1.0 / (ci + co) - 0.5) + 0.5)
    diffuse = base / jnp.pi * _mix(fd, ss, p["subsurface"])[..., None] * (1.0 - metallic)

    c_sheen = _mix(1.0, tint, p["sheen_tint"])
    sheen = fh[..., None] * p["sheen"] * c_sheen * (1.0 - metallic)

    alpha = jnp.maximum(0.001, rough * rough)
    c_spec0 = _mix(p["specular"] * 0.08 * _mix(1.0, tint, p["specular_tint"]), base, metallic)
    f_s = _mix(c_spec0, 1.0, fh[..., None])
    g_s = _g1_ggx(ci, alpha) * _g1_ggx(co, alpha)
    specular = (nd.d_ggx(ch, alpha) * g_s / (4.0 * ci * co))[..., None] * f_s

    a_cc = _mix(0.1, 0.001, p["clearcoat_gloss"])
    g_r = _g1_ggx(ci, 0.25) * _g1_ggx(co, 0.25)
    f_r = _mix(0.04, 1.0, fh)
    clearcoat = (0.25 * p["clearcoat"] * nd.d_gtr(ch, a_cc, 1.0) * g_r * f_r / (4.0 * ci * co))[..., None]

    mask = m[..., None]
    parts = {"diffuse": diffuse, "sheen": sheen, "specular": specular, "clearcoat": clearcoat}
    return {k: jnp.where(mask, jnp.broadcast_to(v, wi.shape[:-1] + (3,)), 0.0) for k, v in parts.items()}


def eval_disney(p, wi, wo):
    c = disney_components(p, wi, wo)
    return c["diffuse"] + c["sheen"] + c["specular"] + c["clearcoat"]


# defaults of Disney's BRDF Explorer (disney.brdf)
DISNEY = register(
    Model(
        name="disney",
        params=(
            Param("base_color", 0.0, 1.0, 0.5, rgb=True, doc="base colour C (linear RGB)"),
            Param("metallic", 0.0, 1.0, 0.0, doc="0 dielectric, 1 metal"),
            Param("subsurface", 0.0, 1.0, 0.0, doc="blend of the diffuse towards the subsurface approximation"),
            Param("specular", 0.0, 1.0, 0.5, doc="dielectric normal reflectance = 0.08 specular"),
            Param("specular_tint", 0.0, 1.0, 0.0, doc="tint the dielectric specular towards the base colour"),
            Param("roughness", 0.0, 1.0, 0.5, doc="perceptual roughness, α = roughness²"),
            Param("sheen", 0.0, 1.0, 0.0, doc="grazing sheen lobe strength"),
            Param("sheen_tint", 0.0, 1.0, 0.5, doc="tint the sheen towards the base colour"),
            Param("clearcoat", 0.0, 1.0, 0.0, doc="clearcoat lobe strength (×0.25)"),
            Param("clearcoat_gloss", 0.0, 1.0, 1.0, doc="clearcoat glossiness: α_c = mix(0.1, 0.001, gloss)"),
        ),
        eval_fn=eval_disney,
        summary="Disney principled BRDF (Burley 2012), isotropic: diffuse+retro, sheen, GTR2 specular, GTR1 clearcoat.",
        reciprocal=True,
        energy_conserving=False,
        fitted=False,
        tags=("disney",),
    )
)
