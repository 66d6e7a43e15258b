"""The models of Löw, Kronander, Ynnerman & Unger 2012, "BRDF models for accurate and efficient rendering of
glossy surfaces" (ToG 31(1), article 9), in the exact forms their published per-material fits (the paper's
supplemental material, collected as `low_*_E1.fit` / `low_*_E2.fit` by the BBM project) were made with.

The forms are transcribed from BBM (github.com/bsdfbenchmark/bbm): include/bsdfmodel/lowsmooth.h,
include/bsdfmodel/lowmicrofacet.h, include/ndf/low.h, include/bsdfmodel/low.h (the fit variants), with the
helpers they use: include/bsdfmodel/microfacet.h (the normalisation factor, here π = `microfacet_n::Cook`),
include/maskingshadowing/vgroove.h, include/bbm/fresnel_cook.h (`brdffit.terms.fresnel.cook`),
include/ndf/beckmann.h (unnormalised, `Normalize = false`), include/bsdfmodel/ashikhminshirley.h,
include/bsdfmodel/scaledmodel.h (the `albedo` scale) and include/bsdfmodel/lambertian.h (albedo/π). Every
published field keeps its meaning: IOR-valued fields are IORs, roughness is the Beckmann RMS slope m,
sharpness the Phong-like exponent n, and there are no unit conversions (no angles appear as parameters).
The equation numbers of the paper are those BBM's comments cite. docs/models.md, "Models after Ngan".

Every model is `kd/π + a · lobe` (`linear_model`), a = the lobe's linear RGB albedo (A or ks), the lobe per
unit a with one shape for the three channels; zero below the horizon. Notation: wi, wo unit directions in the
local frame (normal +z), h = (wi + wo)/|wi + wo|, Ip, Op the projections of wi, wo on the tangent plane
(their x, y components), F(η, c) the Cook-Torrance Fresnel form.

- `low-smooth` (Eqs. 10, 12, 14, smooth-surface model, G = 1):
      lobe = (1 + B ‖Ip + Op‖²)^(−C) · F(η, cos θd),  cos θd = √(1 − ¼ ‖Ip − Op‖²)   (A scales it).
  cos θd here is Löw's tangent-plane expression (Eq. 14), not h·wi: it equals √(h·wi² + (cos θi − cos θo)²/4).
- `low-microfacet` (Eq. 15 with BBM's `lowmicrofacetfit`): the ABC distribution S = (1 + B (1 − cos θh))^(−C)
  (unnormalised: A is free), V-groove G (Torrance & Sparrow 1967 / Cook & Torrance 1982), F at h·wi, and the
  normalisation factor π of the supplemental fits (BBM: "an additional (incorrect) normalization factor of
  π"; the paper's Eq. 15 has none):
      lobe = S(θh) · G(wi, wo) · F(η, h·wi) / (π cos θi cos θo).
- `low-cook-torrance` (BBM `lowcooktorrance` = `cooktorrance`, "mirrors the original Cook-Torrance"): the
  Beckmann distribution without 1/π, exp(−tan²θh/m²)/(m² cos⁴θh) = π D_Beckmann(m), V-groove G, F(η, h·wi)
  and the factor 1/π of Cook & Torrance 1982:
      lobe = exp(−tan²θh/m²)/(m² cos⁴θh) · G · F(η, h·wi) / (π cos θi cos θo) = D_Beckmann G F/(cos θi cos θo).
  This is 4× the Walter-normalised microfacet lobe and π× our `cook-torrance` (which also uses Schlick F).
- `low-ashikhmin-shirley` (BBM `lowashikhminshirley`: Ashikhmin & Shirley 2000, isotropic specular term with
  the Cook-Torrance Fresnel of an IOR instead of Schlick's):
      lobe = (n + 1)/(8π) · cos^n θh · F(η, h·wi) / ((h·wi) max(cos θi, cos θo)).
  The published field `fresnelReflectance` of LowAshikhminShirley holds this IOR (BBM `ior::ior`), so it is
  our `eta`.

Energy: only `low-ashikhmin-shirley` promises albedo ≤ 1 (for ks ≤ 1: F ≤ 1 for η ≥ 1, and Ashikhmin-
Shirley's lobe has albedo ≤ 1 at F = 1). The ABC lobes are unnormalised (A carries the scale) and the
Cook-Torrance variant's albedo is 4 F at small m (3.84 at m = 0.05, η = 100, normal incidence; tests).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from brdffit.geometry import dot
from brdffit.models.base import linear_model, roughness_of, roughness_of_exponent
from brdffit.models.microfacet import shading_frame
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.terms import fresnel as fr
from brdffit.terms import ndf as nd
from brdffit.terms import shadowing as sh

INF = math.inf


def _rgb(x):
    return jnp.broadcast_to(x[..., None], x.shape + (3,))


def _sin2_h(h):
    """sin²θh = h_x² + h_y² of the unit half vector (accurate near the peak, unlike 1 − cos²θh)."""
    return jnp.minimum(h[..., 0] ** 2 + h[..., 1] ** 2, 1.0)


def _cos_pow(h, n):
    """cos^n θh of the unit half vector, for n up to 1e6 without loss: exp(½ n log1p(−sin²θh)) near the
    peak (cos²θh ≥ ½, where log cos θh would lose the digits of 1 − cos θh), exp(n log cos θh) elsewhere;
    0 for cos θh ≤ 0."""
    hz = h[..., 2]
    near = hz * hz >= 0.5
    log_near = 0.5 * jnp.log1p(-jnp.where(near, _sin2_h(h), 0.0))
    log_far = jnp.log(jnp.where(near | (hz <= 0), 1.0, hz))
    return jnp.where(hz > 0, jnp.exp(n * jnp.where(near, log_near, log_far)), 0.0)


# Bounds contain every published value (low_*_E1.fit, low_*_E2.fit; ranges in docs/formats.md) with margin.
A_ALBEDO = Param("A", 0.0, INF, 1.0, rgb=True, doc="Löw's A: linear RGB scale of the (unnormalised) lobe")
B_ABC = Param("B", 1.0, 1e8, 100.0, doc="Löw's B: sharpness of the ABC lobe (published 6.6 … 8.1e6)")
C_ABC = Param("C", 0.01, 10.0, 1.0, doc="Löw's C: fall-off exponent of the ABC lobe (published 0.014 … 2.7)")
ETA = Param("eta", 1.0, 100.0, 1.5, doc="index of refraction of the Cook-Torrance Fresnel (published 1.03 … 100)")


# ----------------------------------------------------------------------------------------------- low-smooth


def low_smooth_lobe(p, wi, wo):
    """Löw et al. 2012 smooth-surface lobe per unit A (Eqs. 10, 12, 14; BBM include/bsdfmodel/lowsmooth.h):
    (1 + B ‖Ip + Op‖²)^(−C) · F_cook(η, cos θd), cos θd = √max(0, 1 − ¼ ‖Ip − Op‖²), Ip = (wi.x, wi.y),
    Op = (wo.x, wo.y). The power is exp(−C log1p(B ‖Ip + Op‖²))."""
    m = (wi[..., 2] > 0) & (wo[..., 2] > 0)
    sx, sy = wi[..., 0] + wo[..., 0], wi[..., 1] + wo[..., 1]
    dx, dy = wi[..., 0] - wo[..., 0], wi[..., 1] - wo[..., 1]
    dp2 = sx * sx + sy * sy
    c2 = 1.0 - 0.25 * (dx * dx + dy * dy)
    live = c2 > 0
    cos_d = jnp.where(live, jnp.sqrt(jnp.where(live, c2, 1.0)), 0.0)
    s = jnp.exp(-p["C"] * jnp.log1p(p["B"] * dp2))
    v = s * fr.cook(p["eta"], cos_d)
    return _rgb(jnp.where(m, v, 0.0))


LOW_SMOOTH = register(
    linear_model(
        "low-smooth",
        (B_ABC, C_ABC, ETA),
        low_smooth_lobe,
        "Löw et al. 2012 smooth surface: kd/π + A (1 + B‖Ip+Op‖²)^(−C) F_cook(η, cosθd), "
        "cosθd = √(1 − ‖Ip−Op‖²/4).",
        lobe_albedos=(A_ALBEDO,),
        identifiable=(("B", 10.0, 3e3), ("C", 0.5, 2.0), ("eta", 1.2, 3.0)),
        fitted=False,
        tags=("post-ngan",),
    )
)


# ------------------------------------------------------------------------------------------- low-microfacet


def low_microfacet_lobe(p, wi, wo):
    """Löw et al. 2012 microfacet lobe per unit A as in their published fits (Eq. 15; BBM
    include/bsdfmodel/lowmicrofacet.h with `lowmicrofacetfit` of include/bsdfmodel/low.h, include/ndf/low.h):
    S(θh) G_vgroove F_cook(η, h·wi) / (π cos θi cos θo), S = (1 + B (1 − cos θh))^(−C) unnormalised
    (`brdffit.terms.ndf.abc_shape`). BBM evaluates F at ½(wi·h + wo·h), which equals h·wi."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    s = nd.abc_shape(h[..., 2], p["B"], p["C"], sin2_h=_sin2_h(h))
    g = sh.g_vgroove(wi, wo, h)
    v = s * g * fr.cook(p["eta"], hwi) / (jnp.pi * ci * co)
    return _rgb(jnp.where(m, v, 0.0))


LOW_MICROFACET = register(
    linear_model(
        "low-microfacet",
        (B_ABC, C_ABC, ETA),
        low_microfacet_lobe,
        "Löw et al. 2012 microfacet (published-fit form): kd/π + A (1 + B(1−cosθh))^(−C) G_vgroove "
        "F_cook(η, h·wi)/(π cosθi cosθo).",
        lobe_albedos=(A_ALBEDO,),
        identifiable=(("B", 10.0, 3e3), ("C", 0.5, 2.0), ("eta", 1.2, 3.0)),
        fitted=False,
        tags=("post-ngan",),
    )
)


# ---------------------------------------------------------------------------------------- low-cook-torrance


def low_cook_torrance_lobe(p, wi, wo):
    """Cook-Torrance as in Löw et al. 2012's fits (BBM include/bsdfmodel/low.h `lowcooktorrance` =
    include/bsdfmodel/cooktorrance.h): exp(−tan²θh/m²)/(m² cos⁴θh) · G_vgroove · F_cook(η, h·wi) /
    (π cos θi cos θo). The unnormalised Beckmann term is π D_Beckmann (`brdffit.terms.ndf.d_beckmann`), so
    this is D_Beckmann G F / (cos θi cos θo).

    tan²θh is taken as (h_x² + h_y²)/h_z² and the term as exp(−tan²θh/m² − 4 ln cos θh)/m², guarded so that
    it underflows to 0 (value and tangent) instead of 0/0 at grazing half vectors."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    hz = jnp.where(h[..., 2] > 0, h[..., 2], 1.0)
    m2 = p["m"] ** 2
    e = -_sin2_h(h) / (hz * hz) / m2 - 4.0 * jnp.log(hz)
    live = m & (h[..., 2] > 0) & (e > -745.0)
    d = jnp.where(live, jnp.exp(jnp.where(live, e, 0.0)), 0.0) / m2
    g = sh.g_vgroove(wi, wo, h)
    v = d * g * fr.cook(p["eta"], hwi) / (jnp.pi * ci * co)
    return _rgb(jnp.where(m, v, 0.0))


LOW_COOK_TORRANCE = register(
    linear_model(
        "low-cook-torrance",
        (Param("m", 0.001, 3.0, 0.2, doc="Beckmann RMS slope (published 0.0018 … 2.09)"), ETA),
        low_cook_torrance_lobe,
        "Cook-Torrance as fitted by Löw et al. 2012: kd/π + ks exp(−tan²θh/m²)/(m² cos⁴θh) G_vgroove "
        "F_cook(η, h·wi)/(π cosθi cosθo).",
        identifiable=(("m", 0.05, 0.6), ("eta", 1.2, 3.0)),
        fitted=False,
        tags=("post-ngan",),
        sampling_roughness=roughness_of("m"),
    )
)


# ------------------------------------------------------------------------------------ low-ashikhmin-shirley


def low_ashikhmin_shirley_lobe(p, wi, wo):
    """Ashikhmin & Shirley 2000 isotropic specular term with the Cook-Torrance Fresnel of an IOR, as in Löw
    et al. 2012's fits (BBM include/bsdfmodel/low.h `lowashikhminshirley`, include/bsdfmodel/
    ashikhminshirley.h): (n + 1)/(8π) cos^n θh F_cook(η, h·wi) / ((h·wi) max(cos θi, cos θo)), cos^n θh
    by `_cos_pow` (no loss near the peak for n up to 1e6).

    Energy conserving for ks ≤ 1: F_cook ≤ 1 for η ≥ 1, and with dωo = 4 (h·wi) dωh the albedo is
    ≤ ∫ (n + 1)/(2π) cos^n θh dωh = 1 (as for `ashikhmin-shirley`)."""
    m, ci, co, h, _ = shading_frame(wi, wo)
    hwi = jnp.where(m, dot(h, wi), 1.0)
    n = p["n"]
    cos_n = _cos_pow(h, n)
    v = (n + 1.0) / (8.0 * jnp.pi) * cos_n * fr.cook(p["eta"], hwi)
    v = v / (hwi * jnp.maximum(ci, co))
    return _rgb(jnp.where(m, v, 0.0))


LOW_ASHIKHMIN_SHIRLEY = register(
    linear_model(
        "low-ashikhmin-shirley",
        (Param("n", 0.001, 1e6, 50.0, doc="Phong-like exponent (published 0.002 … 6.2e5)"), ETA),
        low_ashikhmin_shirley_lobe,
        "Ashikhmin-Shirley as fitted by Löw et al. 2012: kd/π + ks (n+1)/(8π) cos^n θh F_cook(η, h·wi)"
        "/((h·wi) max(cosθi, cosθo)).",
        energy_conserving=True,
        identifiable=(("n", 5.0, 2000.0), ("eta", 1.2, 3.0)),
        fitted=False,
        tags=("post-ngan",),
        sampling_roughness=roughness_of_exponent(),
    )
)
