"""Fresnel reflectance: Schlick, exact dielectric (with total internal reflection), conductor n + ik.

All functions broadcast: `cos_i` has shape (...), and the index arguments broadcast against it (pass an RGB
index as shape (3,) with `cos_i[..., None]` to get (..., 3)).
"""

from __future__ import annotations

import jax.numpy as jnp


def schlick(f0, cos_i):
    """Schlick 1994, 'An Inexpensive BRDF Model for Physically-based Rendering', Eq. 15:
    F = F0 + (1 − F0)(1 − cosθ)^5."""
    c = jnp.clip(cos_i, 0.0, 1.0)
    return f0 + (1.0 - f0) * (1.0 - c) ** 5


def f0_from_ior(eta):
    """Normal-incidence reflectance of a dielectric: ((η − 1)/(η + 1))² (Born & Wolf §1.5.3)."""
    return ((eta - 1.0) / (eta + 1.0)) ** 2


def schlick_ior(eta, cos_i):
    """Schlick with F0 from the relative index η."""
    return schlick(f0_from_ior(eta), cos_i)


def dielectric(cos_i, eta):
    """Exact unpolarised Fresnel reflectance of a dielectric interface (Born & Wolf §1.5.2, Eqs. 21a–b).

    eta = η_t/η_i, the index on the far side over the index on the side of the incident ray, for a ray with
    cos_i > 0 (on the side the normal points to). For cos_i < 0 the ray comes from the other side and the
    relative index is inverted (so a ray leaving glass uses 1/η). Past the critical angle (sin θt ≥ 1) the
    reflectance is 1 (total internal reflection).

    R_s = ((η_i cosθi − η_t cosθt)/(η_i cosθi + η_t cosθt))², R_p = ((η_t cosθi − η_i cosθt)/(η_t cosθi +
    η_i cosθt))², F = (R_s + R_p)/2.
    """
    cos_i = jnp.asarray(cos_i)
    eta = jnp.asarray(eta)
    eta_rel = jnp.where(cos_i >= 0, eta, 1.0 / eta)
    c = jnp.abs(cos_i)
    sin2_t = (1.0 - c**2) / eta_rel**2
    tir = sin2_t >= 1.0
    cos_t = jnp.sqrt(jnp.maximum(0.0, 1.0 - sin2_t))
    rs = (c - eta_rel * cos_t) / (c + eta_rel * cos_t)
    rp = (eta_rel * c - cos_t) / (eta_rel * c + cos_t)
    f = 0.5 * (rs**2 + rp**2)
    return jnp.where(tir, 1.0, f)


def conductor(cos_i, eta, k):
    """Exact unpolarised Fresnel reflectance of a conductor with complex relative index η + ik.

    Closed form of Born & Wolf §14.2 as written by Pharr, Jakob & Humphreys, PBRT 3rd ed. §8.2.1 (FrConductor):
    a² + b² = √((η² − k² − sin²θ)² + 4η²k²), a = √((a² + b² + η² − k² − sin²θ)/2),
    R_s = (a² + b² − 2a cosθ + cos²θ)/(a² + b² + 2a cosθ + cos²θ),
    R_p = R_s (cos²θ (a² + b²) − 2a cosθ sin²θ + sin⁴θ)/(cos²θ (a² + b²) + 2a cosθ sin²θ + sin⁴θ),
    F = (R_s + R_p)/2. With k = 0 and η > 1 it equals `dielectric`.
    """
    c = jnp.clip(jnp.asarray(cos_i), 0.0, 1.0)
    c2 = c**2
    s2 = 1.0 - c2
    eta2, k2 = eta**2, k**2
    t0 = eta2 - k2 - s2
    a2b2 = jnp.sqrt(t0**2 + 4.0 * eta2 * k2)
    # a² = (a² + b² + t0)/2, formed without cancellation where t0 < 0 ((a²+b²)² − t0² = 4η²k²), so that it is
    # 0 only where ηk = 0; there the square root's derivative is taken as 0 (not ∞·0 = NaN in a tangent)
    a_sq = jnp.where(t0 >= 0.0, 0.5 * (a2b2 + t0), 2.0 * eta2 * k2 / jnp.where(t0 >= 0.0, 1.0, a2b2 - t0))
    pos = a_sq > 0.0
    a = jnp.where(pos, jnp.sqrt(jnp.where(pos, a_sq, 1.0)), 0.0)
    t1 = a2b2 + c2
    t2 = 2.0 * a * c
    rs = (t1 - t2) / (t1 + t2)
    t3 = c2 * a2b2 + s2**2
    t4 = t2 * s2
    rp = rs * (t3 - t4) / (t3 + t4)
    return 0.5 * (rs + rp)


def conductor_f0(eta, k):
    """Normal-incidence conductor reflectance ((η − 1)² + k²)/((η + 1)² + k²)."""
    return ((eta - 1.0) ** 2 + k**2) / ((eta + 1.0) ** 2 + k**2)


# ------------------------------------------------------------------------------------- Cook-Torrance form
# Löw et al. 2012 (all four of their fitted models) use this form; see brdffit/models/low.py.


def cook(eta, cos_i):
    """Fresnel reflectance in the form of Cook & Torrance 1982 ('A reflectance model for computer graphics',
    ToG 1(1), their Fresnel equation in g and c), as BBM's `fresnel::cook` (include/bbm/fresnel_cook.h)
    evaluates it:

        g = √max(0, η² + c² − 1),  a = (g − c)/(g + c),  b = (c (g + c) − 1)/(c (g − c) + 1),
        F = max(0, ½ a² (1 + b²)),   c = cos θ (h·wi in a microfacet model).

    For η ≥ 1 this is the exact unpolarised dielectric reflectance (= `dielectric`): F = 1 at c = 0 (η > 1),
    ((η − 1)/(η + 1))² at c = 1, and 0 everywhere at η = 1. For η < 1, past the critical angle the clamp
    gives g = 0, a = b = −1, F = 1 (total internal reflection). The square root and the division are guarded
    so that values and tangents stay finite where η² + c² − 1 = 0; at η = 1, c = 0 (no limit there) F = 0.
    """
    c = jnp.asarray(cos_i)
    eta = jnp.asarray(eta)
    g2 = eta * eta + c * c - 1.0
    live = g2 > 0
    g = jnp.where(live, jnp.sqrt(jnp.where(live, g2, 1.0)), 0.0)
    den_a = g + c
    ok = den_a > 0
    # g + c = 0 only at g = c = 0: the limit c → 0 is a = −1 (TIR) for η < 1 and a = 0 along η = 1
    a = jnp.where(ok, (g - c) / jnp.where(ok, den_a, 1.0), jnp.where(eta < 1.0, -1.0, 0.0))
    b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return jnp.maximum(0.5 * a * a * (1.0 + b * b), 0.0)
