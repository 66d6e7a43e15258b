"""Ribardière et al. 2017: the Student-t microfacet model, `student-t`.

M. Ribardière, B. Bringier, D. Meneveaux, L. Simonot, "STD: Student's t-Distribution of Slopes for Microfacet
Based BSDFs", Computer Graphics Forum 36(2), 2017, https://doi.org/10.1111/cgf.13137 — in the form of the
BSDF benchmark (bsdfbenchmark/bbm) include/bsdfmodel/ribardiere.h (isotropic): include/ndf/studentt.h (D, Λ),
include/maskingshadowing/uncorrelated.h (G = G1(wi) G1(wo)), include/bbm/fresnel_cook.h (Cook-Torrance
Fresnel), include/bsdfmodel/microfacet.h (Walter normalisation 4), include/bsdfmodel/scaledmodel.h (albedo).
See docs/models.md, "Models after Ngan".

    f = kd/π + ks D_t(h) G1(wi) G1(wo) F(η, h·wi) / (4 cos θi cos θo)

    D_t = 1 / (π α² cos⁴θh (1 + tan²θh/((γ − 1)α²))^γ)        (`brdffit.terms.ndf_after_ngan.d_student_t`)
    G1  = 1/(1 + Λ), Λ the exact Smith Λ of D_t         (`brdffit.terms.ndf_after_ngan.lambda_student_t`)
    F   = ½ ((g − x)/(g + x))² (1 + ((x(g + x) − 1)/(x(g − x) + 1))²), g = √(η² + x² − 1), x = h·wi

Cook & Torrance's F is the exact unpolarised dielectric Fresnel reflectance for η ≥ 1 (the tests check it
against `brdffit.terms.fresnel.dielectric`); `cook_fresnel` evaluates it with a guarded square root so that
the η-derivative stays finite at η = 1, x = 0 (g = 0). One difference from BBM:
Λ is exact (incomplete beta function) where BBM uses the paper's fitted rational approximation of S2
(Ribardière Eqs. 22–23); no published fits of this model exist to keep a meaning for. The separable Smith G
with an exact Λ bounds the albedo by 1 (F ≤ 1, ks ≤ 1): `energy_conserving` (white furnace tested).
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.geometry import dot, half_vector
from brdffit.models.base import linear_model, roughness_of
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.terms import ndf_after_ngan as nd
from brdffit.terms import shadowing as sh

ALPHA = Param("alpha", 0.001, 1.5, 0.2, doc="Student-t roughness α")
GAMMA = Param("gamma", 1.51, 40.0, 2.0, doc="Student-t tail γ (> 3/2; 2: GGX, ∞: Beckmann)")
ETA = Param("eta", 1.0, 5.0, 1.5, doc="index of refraction η of the Cook-Torrance Fresnel term")


def cook_fresnel(eta, x):
    """Cook & Torrance 1982 Fresnel term (BBM include/bbm/fresnel_cook.h) for η ≥ 1, x = h·wi ∈ [0, 1]:
    F = ½ ((g − x)/(g + x))² (1 + ((x(g + x) − 1)/(x(g − x) + 1))²), g = √(η² + x² − 1); g² is floored at
    1e-300 (only reached at η = 1, x = 0, where F = 1 either way) to keep the tangent finite."""
    g = jnp.sqrt(jnp.maximum(eta * eta + x * x - 1.0, 1e-300))
    a = (g - x) / (g + x)
    b = (x * (g + x) - 1.0) / (x * (g - x) + 1.0)
    return 0.5 * a * a * (1.0 + b * b)


def student_t_lobe(p, wi, wo):
    """D_t(h) G1(wi) G1(wo) F_Cook(η, h·wi) / (4 cos θi cos θo) (module docstring), (..., 3)."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    cis, cos_ = jnp.where(m, ci, 1.0), jnp.where(m, co, 1.0)
    h = jnp.where(m[..., None], half_vector(wi, wo), jnp.array([0.0, 0.0, 1.0]))
    x = jnp.where(m, jnp.clip(dot(h, wi), 0.0, 1.0), 1.0)
    a, g = p["alpha"], p["gamma"]
    d = nd.d_student_t(h[..., 2], a, g)
    g2 = sh.g2_separable(nd.lambda_student_t(cis, a, g), nd.lambda_student_t(cos_, a, g))
    v = d * g2 * cook_fresnel(p["eta"], x) / (4.0 * cis * cos_)
    v = jnp.where(m, v, 0.0)
    return jnp.broadcast_to(v[..., None], v.shape + (3,))


STUDENT_T = register(
    linear_model(
        "student-t",
        (ALPHA, GAMMA, ETA),
        student_t_lobe,
        "Ribardière et al. 2017 Student-t microfacet: kd/π + ks D_t G1 G1 F_Cook(η)/(4 cosθi cosθo), exact Λ.",
        energy_conserving=True,
        tags=("post-ngan",),
        sampling_roughness=roughness_of("alpha"),
        identifiable=(("alpha", 0.05, 0.5), ("gamma", 1.7, 6.0), ("eta", 1.2, 3.0)),
        eval_cost=10.0,
    )
)
