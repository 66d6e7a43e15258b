"""Random numbers, direction sampling and multiple importance sampling for the Monte Carlo estimators.

- Random numbers: a counter-based hash (PCG hash of Jarzynski & Olano, "Hash Functions for GPU Rendering",
  JCGT 9(3), 2020) of (pixel, sample, stream): stateless, so every pixel and sample is independent and
  jit/vmap friendly, and two renders with the same seed use the same numbers (common random numbers:
  spheres of different materials compared under identical sample directions).
- Cosine-weighted hemisphere (Malley's method; PBRT 3rd ed. §13.6.3): pdf = cosθ/π.
- GGX visible-normal sampling (Heitz, "Sampling the GGX Distribution of Visible Normals", JCGT 7(4), 2018):
  h ~ D_wo(h) = G1(wo) max(0, wo·h) D(h) / wo_z, wi = reflect(wo, h), pdf(wi) = G1(wo) D(h) / (4 wo_z).
- MIS weights (Veach 1997, thesis §9.2): balance w_i = p_i/Σp_j, power (β = 2) w_i = p_i²/Σp_j².
All directions here are in the local frame (normal +z) unless stated otherwise; float32.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.render import fastmath, vec
from brdffit.render.vec import V

F32 = jnp.float32
_U = jnp.uint32


def pcg_hash(v):
    """PCG-RXS-M-XS 32-bit hash (Jarzynski & Olano 2020, §2, 'pcg')."""
    v = jnp.asarray(v).astype(_U)
    state = v * _U(747796405) + _U(2891336453)
    word = ((state >> ((state >> _U(28)) + _U(4))) ^ state) * _U(277803737)
    return (word >> _U(22)) ^ word


def key(*ints):
    """Fold integers (arrays broadcast) into one uint32 key by chained hashing."""
    h = _U(0x9E3779B9)
    for x in ints:
        h = pcg_hash(h ^ jnp.asarray(x).astype(_U))
    return h


def uniform(k, stream):
    """U[0, 1) float32 from a key and a stream number (the 24 high bits of the hash)."""
    h = pcg_hash(k ^ pcg_hash(_U(stream) * _U(0x85EBCA6B) + _U(1)))
    return (h >> _U(8)).astype(F32) * F32(1.0 / 16777216.0)


# ---------------------------------------------------------------- cosine hemisphere


def sample_cosine(u1, u2) -> V:
    """Cosine-weighted direction in the local hemisphere (Malley): r = √u1, φ = 2π u2."""
    r = jnp.sqrt(u1)
    sin_phi, cos_phi = fastmath.sincos_turns(u2)
    return V(r * cos_phi, r * sin_phi, jnp.sqrt(jnp.maximum(0.0, 1.0 - u1)))


def pdf_cosine(wi: V):
    return jnp.maximum(wi.z, 0.0) * F32(1.0 / np.pi)


# ---------------------------------------------------------------- GGX visible normals


def ggx_d(h: V, alpha, alpha_y=None):
    """GGX / Trowbridge–Reitz NDF α² / (π (cos²θh (α² − 1) + 1)²), zero below the horizon. With `alpha_y`
    the anisotropic form 1 / (π αx αy (hx²/αx² + hy²/αy² + hz²)²) (Heitz 2014, Eq. 85; αx = `alpha`)."""
    if alpha_y is not None:
        q = h.x * h.x / (alpha * alpha) + h.y * h.y / (alpha_y * alpha_y) + h.z * h.z
        return jnp.where(h.z > 0, 1.0 / (F32(np.pi) * alpha * alpha_y * q * q), 0.0)
    a2 = alpha * alpha
    den = h.z * h.z * (a2 - 1.0) + 1.0
    return jnp.where(h.z > 0, a2 / (F32(np.pi) * den * den), 0.0)


def ggx_g1(w: V, alpha, alpha_y=None):
    """Smith masking for GGX, 2 / (1 + √(1 + α² tan²θ)); with `alpha_y` α² tan²θ is (αx² wx² + αy² wy²)/wz²
    (Heitz 2014, Eq. 86: the projected roughness)."""
    c2 = jnp.maximum(w.z * w.z, 1e-12)
    if alpha_y is not None:
        return 2.0 / (1.0 + jnp.sqrt(1.0 + (alpha * alpha * w.x * w.x + alpha_y * alpha_y * w.y * w.y) / c2))
    tan2 = jnp.maximum(0.0, 1.0 - c2) / c2
    return 2.0 / (1.0 + jnp.sqrt(1.0 + alpha * alpha * tan2))


def sample_ggx_vndf_normal(wo: V, alpha, u1, u2, alpha_y=None) -> V:
    """Heitz 2018, Listing 1: a microfacet normal h (h_z ≥ 0) from the distribution of normals visible from
    wo (wo_z ≥ 0), D_wo(h) = G1(wo) max(0, wo·h) D(h) / wo_z; anisotropic (αx = `alpha`, αy) with `alpha_y`."""
    ay = alpha if alpha_y is None else alpha_y
    vh = vec.normalize(V(alpha * wo.x, ay * wo.y, wo.z))
    lensq = vh.x * vh.x + vh.y * vh.y
    pos = lensq > 0
    inv = jnp.where(pos, jax.lax.rsqrt(jnp.where(pos, lensq, 1.0)), 0.0)
    t1 = V(jnp.where(pos, -vh.y * inv, 1.0), jnp.where(pos, vh.x * inv, 0.0), jnp.zeros_like(inv))
    t2 = vec.cross(vh, t1)
    r = jnp.sqrt(u1)
    sin_phi, cos_phi = fastmath.sincos_turns(u2)  # φ = 2π u2
    p1 = r * cos_phi
    p2 = r * sin_phi
    s = 0.5 * (1.0 + vh.z)
    p2 = (1.0 - s) * jnp.sqrt(jnp.maximum(0.0, 1.0 - p1 * p1)) + s * p2
    nh = t1 * p1 + t2 * p2 + vh * jnp.sqrt(jnp.maximum(0.0, 1.0 - p1 * p1 - p2 * p2))
    return vec.normalize(V(alpha * nh.x, ay * nh.y, jnp.maximum(0.0, nh.z)))


def sample_ggx_vndf(wo: V, alpha, u1, u2, alpha_y=None) -> V:
    """Heitz 2018, Listing 1: a microfacet normal from the distribution of normals visible from wo
    (`sample_ggx_vndf_normal`), and the reflected direction wi = 2 (wo·h) h − wo."""
    return vec.reflect(wo, sample_ggx_vndf_normal(wo, alpha, u1, u2, alpha_y))


def pdf_ggx_vndf(wi: V, wo: V, alpha, alpha_y=None):
    """Density (solid angle) of `sample_ggx_vndf` producing wi: G1(wo) D(h) / (4 wo_z), h = (wi+wo)/|·|."""
    h = vec.normalize(wi + wo)
    woz = jnp.maximum(wo.z, 1e-8)
    p = ggx_g1(wo, alpha, alpha_y) * ggx_d(h, alpha, alpha_y) / (4.0 * woz)
    return jnp.where((wi.z > 0) & (vec.dot(wo, h) > 0), p, 0.0)


# ---------------------------------------------------------------- MIS


def mis_weights(pdfs, heuristic: str = "power"):
    """Veach 1997 §9.2.2–9.2.4, one sample per technique: given pdfs[i][j] = density of technique j at
    the sample drawn from technique i, returns the weight of each sample: balance p_ii/Σ_j p_ij, or power
    (β = 2) p_ii²/Σ_j p_ij²."""
    out = []
    for i, row in enumerate(pdfs):
        if heuristic == "balance":
            num, den = row[i], sum(row)
        elif heuristic == "power":
            num, den = row[i] * row[i], sum(p * p for p in row)
        else:
            raise ValueError(f"unknown MIS heuristic {heuristic!r} (balance or power)")
        out.append(jnp.where(den > 0, num / jnp.where(den > 0, den, 1.0), 0.0))
    return out
