"""Anisotropic microfacet distributions D(m) and their exact Smith Λ(ω), in the local frame (x tangent, y
bitangent, z normal).

Every distribution here is the isotropic one stretched by (αx, αy) along the tangent and bitangent: in slope
space P22(x̃, ỹ) = P22_iso(√((x̃/αx)² + (ỹ/αy)²); 1)/(αx αy), so that with

    u(m) = (m_x/αx)² + (m_y/αy)²  (= tan²θm (cos²φm/αx² + sin²φm/αy²) · m_z²)

D(m) = P22(−m_x/m_z, −m_y/m_z) / m_z⁴ (Heitz 2014, "Understanding the masking-shadowing function in
microfacet-based BRDFs", JCGT 3(2), Eq. 79 and §5.3). Stretching keeps ∫ D(m) (n·m) dω = 1 and gives the
Smith Λ of a direction ω as the isotropic Λ at the projected roughness (Heitz 2014, Eq. 80)

    α(ω)² sin²θ = ωx² αx² + ωy² αy²,

so each Λ below is the isotropic formula of `brdffit.terms.ndf` / `ndf_after_ngan` with α² sin²θ replaced by
ωx² αx² + ωy² αy². With αx = αy = α every function equals its isotropic sibling exactly (tested).

- GGX (Walter et al. 2007 Eq. 33 stretched; Heitz 2014 Eqs. 85–86): D = 1/(π αx αy (m_z² + u)²),
  Λ = (−1 + √(1 + (ωx²αx² + ωy²αy²)/ωz²))/2.
- Beckmann (Heitz 2014 Eqs. 83–84): D = exp(−u/m_z²)/(π αx αy m_z⁴), Λ = (erf(a) − 1)/2 + e^{−a²}/(2a√π),
  a = |ωz|/√(ωx²αx² + ωy²αy²).
- Student-t (Ribardière et al. 2017, "STD: Student's t-Distribution of Slopes for Microfacet Based BSDFs",
  CGF 36(2), Eq. 9 with its anisotropic slope form; BBM include/ndf/studentt.h):
  D = 1/(π αx αy m_z⁴ (1 + u/((γ − 1) m_z²))^γ), Λ = Λ1(cot θ/α(ω); γ) (`ndf_after_ngan.lambda_student_t`).

`m` and `w` are (..., 3) unit vectors; the roughnesses broadcast against their leading shape. Λ uses |ωz|,
is 0 at normal incidence and +inf at the horizon (|ωz| < 1e-150), like the isotropic ones.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from brdffit.terms import ndf_after_ngan as nda
from brdffit.terms.ndf import _SQRT_PI, _TINY_COS


def stretched_u(m, ax, ay):
    """u(m) = (m_x/αx)² + (m_y/αy)² (module docstring)."""
    return (m[..., 0] / ax) ** 2 + (m[..., 1] / ay) ** 2


def projected_a2s2(w, ax, ay):
    """α(ω)² sin²θ = ωx² αx² + ωy² αy² (Heitz 2014, Eq. 80)."""
    return (w[..., 0] * ax) ** 2 + (w[..., 1] * ay) ** 2


def d_ggx_aniso(m, ax, ay):
    """Anisotropic GGX: D = 1/(π αx αy (m_z² + u)²) for m_z > 0, else 0 (Heitz 2014, Eq. 85)."""
    mz = m[..., 2]
    den = mz * mz + stretched_u(m, ax, ay)
    return jnp.where(mz > 0, 1.0 / (jnp.pi * ax * ay * den * den), 0.0)


def d_beckmann_aniso(m, ax, ay):
    """Anisotropic Beckmann: D = exp(−u/m_z²)/(π αx αy m_z⁴) for m_z > 0, else 0 (Heitz 2014, Eq. 83),
    evaluated as exp(−u/m_z² − 4 ln m_z) with the exponent guarded (0 and a zero tangent where it underflows)."""
    mz = m[..., 2]
    pos = mz > 0
    mzs = jnp.where(pos, mz, 1.0)
    e = -stretched_u(m, ax, ay) / (mzs * mzs) - 4.0 * jnp.log(mzs)
    live = pos & (e > -745.0)
    return jnp.where(live, jnp.exp(jnp.where(live, e, 0.0)) / (jnp.pi * ax * ay), 0.0)


def d_student_t_aniso(m, ax, ay, gamma):
    """Anisotropic Student-t: D = 1/(π αx αy m_z⁴ (1 + u/((γ − 1) m_z²))^γ) for m_z > 0, γ > 1, written as
    m_z^{2γ−4} / (π αx αy (m_z² + u/(γ − 1))^γ) in log space (no overflow at grazing)."""
    mz = m[..., 2]
    pos = mz > 0
    mzs = jnp.where(pos, mz, 1.0)
    den = mzs * mzs + stretched_u(m, ax, ay) / (gamma - 1.0)
    logd = (2.0 * gamma - 4.0) * jnp.log(mzs) - gamma * jnp.log(den) - jnp.log(jnp.pi * ax * ay)
    return jnp.where(pos, jnp.exp(logd), 0.0)


def _cos_and_a2s2(w, ax, ay):
    c0 = jnp.abs(w[..., 2])
    ok = c0 > _TINY_COS
    return ok, jnp.where(ok, c0, 1.0), projected_a2s2(w, ax, ay)


def lambda_ggx_aniso(w, ax, ay):
    """Smith Λ of anisotropic GGX (Heitz 2014, Eq. 86 with Eq. 80): (−1 + √(1 + (ωx²αx² + ωy²αy²)/ωz²))/2,
    evaluated without cancellation as t/(2|ωz| (√(ωz² + t) + |ωz|)), t = ωx²αx² + ωy²αy²."""
    ok, c, t = _cos_and_a2s2(w, ax, ay)
    return jnp.where(ok, t / (2.0 * c * (jnp.sqrt(c * c + t) + c)), jnp.inf)


def lambda_beckmann_aniso(w, ax, ay):
    """Exact Smith Λ of anisotropic Beckmann (Heitz 2014, Eq. 84 with Eq. 80):
    Λ = (erf(a) − 1)/2 + exp(−a²)/(2a√π), a = |ωz|/√(ωx²αx² + ωy²αy²); 0 at normal incidence."""
    ok, c, t = _cos_and_a2s2(w, ax, ay)
    tilted = t > 0
    a = c / jnp.sqrt(jnp.where(tilted, t, 1.0))
    lam = jnp.maximum(0.5 * (jnp.exp(-a * a) / (a * _SQRT_PI) - jax.lax.erfc(a)), 0.0)
    return jnp.where(ok, jnp.where(tilted, lam, 0.0), jnp.inf)


def lambda_student_t_aniso(w, ax, ay, gamma):
    """Exact Smith Λ of the anisotropic Student-t: the isotropic Λ1(cot θ/α(ω); γ) of
    `ndf_after_ngan.lambda_student_t` at the projected roughness α(ω) = √((ωx²αx² + ωy²αy²)/(ωx² + ωy²))
    (Heitz 2014, Eq. 80: a stretched distribution's Λ). Interpolated from the same table of ln(1 + Λ1) over
    ln ν as the isotropic one when γ is a scalar (the stretch only shifts ln ν), else per element."""
    ok, c, t = _cos_and_a2s2(w, ax, ay)
    tilted = ok & (t > 0)
    # ln ν = ln(cot θ / α(ω)) = ln |ωz| − ½ ln(ωx²αx² + ωy²αy²)
    x = jnp.where(tilted, jnp.log(c) - 0.5 * jnp.log(jnp.where(tilted, t, 1.0)), 0.0)
    if jnp.ndim(gamma) == 0:
        x_hi = jax.lax.stop_gradient(nda._x_hi_student_t(gamma))
        lam = nda.tabulated_lambda(nda._lambda_student_t_nu, gamma, x_hi, x, nda.table_nodes(2 * nda.TABLE_NODES))
    else:
        lam = nda._lambda_student_t_nu(x, gamma)
    return jnp.where(ok, jnp.where(tilted, lam, 0.0), jnp.inf)
