"""Bagher et al. 2012: the shifted gamma distribution (SGD) microfacet model, `sgd`.

M. M. Bagher, C. Soler, N. Holzschuch, "Accurate fitting of measured reflectances using a Shifted Gamma
micro-facet distribution", Computer Graphics Forum 31(4), 2012, https://doi.org/10.1111/j.1467-8659.2012.03147.x
— in the exact form of the BSDF benchmark (bsdfbenchmark/bbm) with which their per-material fits
(../shared/data/published_fits/bagher_sgd.fit) are published: include/bsdfmodel/bagher.h (model, modified
Schlick Fresnel), include/ndf/sgd.h (D and the fitted G1), include/bsdfmodel/microfacet.h (Cook normalisation
π), include/maskingshadowing/uncorrelated.h (G = G1(wi) G1(wo)), include/bsdfmodel/scaledmodel.h (albedo),
include/bbm/fresnel_schlick.h. See docs/models.md, "Models after Ngan".

    f = kd/π + ks ⊙ D(h) G1(wi) G1(wo) F(h·wi) / (π cos θi cos θo)              (per RGB channel)

    D     = K P22(tan²θh) / (π cos⁴θh),  P22(t) = exp(−(α + t/α)) / (α + t/α)^p   (`brdffit.terms.ndf_after_ngan.d_sgd`)
    G1(ω) = 1 + Λ (1 − exp(c (θ − θ0)^k))  for θ > θ0, else 1;  θ the polar angle of ω        (Bagher §5)
    F(x)  = F0 + (1 − F0)(1 − x)^5 − F1 x                                          (Bagher's modified Schlick)

Every shape parameter is per channel (RGB), as published. Differences from the BBM form, each leaving the
published parameters their meaning:
- K is not a parameter: BBM's K is the normalisation of D, which our D carries exactly (K = 1/(α Γ(1−p, α)),
  `brdffit.terms.ndf_after_ngan.sgd_norm`); a published (albedo, K) maps to ks = albedo·K_pub/K(α, p) so
  that the product ks·D is the published one (`brdffit.data.published`). The published K agree with K(α, p) to ~1e-5
  relative (the precision printed; tests/test_models_post_ngan.py).
- The fitted G1 and the modified F can be negative for some parameters (c (θ − θ0)^k large; F1 > F0 + ...);
  there BBM's BRDF is negative, ours clamps G1 and F at 0. Elsewhere they are identical.
- BBM's D returns 0 where (α + t/α)^p < machine epsilon; this never happens for p ≥ 0 and α ≤ 1 (the power
  is ≥ α^p ≥ 1e-5^2), so it is omitted.

`ks` here is the lobe's linear RGB albedo (BBM's Bagher `albedo`); `kd` the Lambertian albedo.
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.geometry import dot, half_vector
from brdffit.models.base import linear_model
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.models.space import FitSpace
from brdffit.terms import ndf_after_ngan as nd

PARAMS = (
    Param("alpha", 1e-5, 1.0, 0.05, rgb=True, doc="SGD roughness α (Bagher 2012 §4)"),
    Param("p", 0.0, 1.9, 0.64, rgb=True, doc="SGD shape p (power of the shifted gamma)"),
    Param("F0", 0.0, 10.0, 1.0, rgb=True, doc="modified Schlick F0 (BBM eta[0])"),
    Param("F1", -1.0, 10.0, 0.0, rgb=True, doc="modified Schlick linear term F1 (BBM eta[1])"),
    Param("Lambda", 1e-8, 1e8, 1.0, rgb=True, doc="fitted G1 scale Λ (Bagher §5)"),
    Param("c", 1e-8, 1e110, 1e-3, rgb=True, doc="fitted G1 rate c"),
    Param("k", 1.0, 1000.0, 10.0, rgb=True, doc="fitted G1 exponent k"),
    Param("theta0", -1.5707963267948966, 1.5707963267948966, 1.0, rgb=True, doc="fitted G1 onset θ0 (rad)"),
)


def bagher_g1(w, lam, c, k, theta0):
    """Bagher's fitted masking term (BBM include/ndf/sgd.h): G1 = 1 + Λ (1 − exp(c (θ − θ0)^k)) for θ > θ0
    and 1 otherwise, θ = angle between ω and the normal; clamped at 0 (see the module docstring). `w` (..., 3),
    the params (3,): returns (..., 3). Evaluated as 1 − Λ expm1(exp(ln c + k ln(θ − θ0))), with the overflow
    branch (exponent > 700, where G1 = 0 for any Λ ≥ 1e-8) guarded so that values and tangents stay finite."""
    theta = jnp.arctan2(jnp.sqrt(w[..., 0] ** 2 + w[..., 1] ** 2), w[..., 2])[..., None]
    d = theta - theta0
    on = d > 0
    ds = jnp.where(on, d, 1.0)
    log_t = jnp.log(c) + k * jnp.log(ds)
    small = log_t < jnp.log(700.0)
    t = jnp.exp(jnp.where(small, log_t, 0.0))
    g = jnp.where(small, 1.0 - lam * jnp.expm1(t), 0.0)
    return jnp.where(on, jnp.maximum(g, 0.0), 1.0)


def bagher_fresnel(f0, f1, x):
    """Bagher's modified Schlick Fresnel (BBM include/bsdfmodel/bagher.h, fresnel::bagher):
    F = F0 + (1 − F0)(1 − x)^5 − F1 x, x = h·wi; clamped at 0."""
    return jnp.maximum(f0 + (1.0 - f0) * (1.0 - x) ** 5 - f1 * x, 0.0)


def sgd_lobe(p, wi, wo):
    """D_SGD(h) G1(wi) G1(wo) F(h·wi) / (π cos θi cos θo) per channel (module docstring), (..., 3)."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    cis, cos_ = jnp.where(m, ci, 1.0), jnp.where(m, co, 1.0)
    h = jnp.where(m[..., None], half_vector(wi, wo), jnp.array([0.0, 0.0, 1.0]))
    x = jnp.where(m, jnp.clip(dot(h, wi), 0.0, 1.0), 1.0)[..., None]
    d = nd.d_sgd(h[..., 2:3], p["alpha"], p["p"])
    g1 = (p["Lambda"], p["c"], p["k"], p["theta0"])
    g = bagher_g1(wi, *g1) * bagher_g1(wo, *g1)
    v = d * g * bagher_fresnel(p["F0"], p["F1"], x) / (jnp.pi * cis * cos_)[..., None]
    return jnp.where(m[..., None], v, 0.0)


SGD = register(
    linear_model(
        "sgd",
        PARAMS,
        sgd_lobe,
        "Bagher et al. 2012 shifted gamma microfacet: kd/π + ks D_SGD G1 G1 F/(π cosθi cosθo), "
        "fitted G1 and modified Schlick F, per-channel shape params (BBM bagher.h).",
        rgb_lobe=True,
        tags=("post-ngan",),
        # measured: the lobe on the 909,696 standard-set bins takes 193 ms, GGX's 60 ms (2-core CPU, float64)
        eval_cost=3.2,
        space=FitSpace(
            PARAMS,
            # the channels are independent problems (every shape param is per channel); the start grid spans the
            # D shape and F0 (6 × 6 × 6), with the fitted G1 starting as a mild correction (G1(80°) ≈ 0.9: where
            # it is ≈ 1, its four params have no gradient and LM sends them to the bounds of "no correction")
            separable=True,
            grid_params=("alpha", "p", "F0"),
            start_values=(("F1", 0.1), ("Lambda", 1.0), ("c", 0.1), ("k", 5.0), ("theta0", 0.4)),
            jointly_determined=("Lambda", "c", "k", "theta0"),
            # θ0 at π/2 is G1 ≡ 1, where LM cannot move the other three: polish again from the mild correction
            restart_at_upper=("theta0", ("Lambda", "c", "k", "theta0")),
            identifiable=(
                ("alpha", 0.01, 0.3), ("p", 0.2, 1.2), ("F0", 0.5, 1.5), ("F1", 0.0, 0.5), ("Lambda", 0.5, 3.0),
                ("c", 0.01, 1.0), ("k", 2.0, 10.0), ("theta0", 0.0, 0.8),
            ),
        ),
    )
)
