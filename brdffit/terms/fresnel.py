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
