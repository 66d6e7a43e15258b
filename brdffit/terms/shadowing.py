"""Shadowing-masking terms G.

Smith forms take Λ values (from `brdffit.terms.ndf`); the others take the directions wi, wo (..., 3) and, where
needed, the half vector h (..., 3), all in the local frame (normal +z). Every function returns shape (...).

Ordering (Heitz 2014, §6): for Λ ≥ 0, G1(wi) G1(wo) ≤ 1/(1 + Λi + Λo) ≤ min(G1(wi), G1(wo)) — the
height-correlated form is never below the separable one (the separable form counts the correlation between
masking and shadowing twice), and both are ≤ G1 of either direction, which is what bounds the microfacet
albedo by 1.
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.geometry import dot


def g1_smith(lam):
    """Smith 1967 masking G1 = 1/(1 + Λ) (Heitz 2014, Eq. 43). 0 where Λ = +inf (horizon)."""
    return 1.0 / (1.0 + lam)


def g2_separable(lam_i, lam_o):
    """Separable (uncorrelated) Smith masking-shadowing G1(wi) G1(wo) (Walter et al. 2007, Eq. 23; Heitz
    2014, Eq. 98)."""
    return g1_smith(lam_i) * g1_smith(lam_o)


def g2_height_correlated(lam_i, lam_o):
    """Height-correlated Smith masking-shadowing 1/(1 + Λ(wi) + Λ(wo)) (Heitz 2014, Eq. 99)."""
    return 1.0 / (1.0 + lam_i + lam_o)


def _cos_pos(w):
    return jnp.maximum(w[..., 2], 0.0)


def g_implicit(wi, wo):
    """'Implicit' G = cos θi cos θo (clamped at 0), which cancels the 1/(4 cos θi cos θo) of the microfacet
    BRDF (e.g. Hoffman 2010, 'Crafting physically motivated shading models', §5)."""
    return _cos_pos(wi) * _cos_pos(wo)


def _safe_pos(x):
    ok = x > 0
    return ok, jnp.where(ok, x, 1.0)


def g_vgroove(wi, wo, h):
    """Cook & Torrance 1982 V-groove term (after Torrance & Sparrow 1967), docs/models.md:
    G = min(1, 2 cos θh cos θo/(h·wo), 2 cos θh cos θi/(h·wi)); 0 where a direction is below the horizon."""
    ch = h[..., 2]
    okh_o, hwo = _safe_pos(dot(h, wo))
    okh_i, hwi = _safe_pos(dot(h, wi))
    g = jnp.minimum(1.0, jnp.minimum(2.0 * ch * wo[..., 2] / hwo, 2.0 * ch * wi[..., 2] / hwi))
    ok = okh_o & okh_i & (wi[..., 2] > 0) & (wo[..., 2] > 0) & (ch > 0)
    return jnp.where(ok, g, 0.0)


def g_kelemen(wi, wo, h):
    """Kelemen & Szirmay-Kalos 2001, 'A microfacet based coupled specular-matte BRDF model with importance
    sampling': G = cos θi cos θo / (h·wi)² (their approximation of the Cook-Torrance term; with the
    1/(4 cos θi cos θo) of the microfacet BRDF it leaves 1/(4 (h·wi)²))."""
    okh, hwi = _safe_pos(dot(h, wi))
    return jnp.where(okh, g_implicit(wi, wo) / (hwi * hwi), 0.0)
