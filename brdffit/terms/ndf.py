"""Isotropic microfacet normal distributions D and their Smith Λ functions.

Every D is a function of cos θh = n·m (shape (...)) and a roughness, normalised so that the projected area
of the microfacets is one, ∫ D(m) (n·m) dω_m = 1 (Walter et al. 2007, Eq. 4), and is 0 for cos θh ≤ 0.
Every Λ is a function of cos θ of a direction ω (masking/shadowing direction) and the same roughness;
G1(ω) = 1/(1 + Λ(ω)) (Smith 1967; see `brdffit.terms.shadowing`). Λ is 0 at normal incidence and +inf at the
horizon (cos θ = 0).

All functions broadcast their arguments and are safe under jax.jvp / jax.grad with respect to the roughness
parameters: branches that could produce inf or NaN are fed a harmless value (the "double where" trick) so
that neither the value nor the tangent of the selected branch is polluted.

References
- Blinn 1977, "Models of light reflection for computer synthesized pictures" (Phong distribution).
- Beckmann & Spizzichino 1963; Walter, Marschner, Li, Torrance 2007, "Microfacet models for refraction through
  rough surfaces" (EGSR), Eqs. 25–27 (Beckmann), 32–34 (GGX).
- Trowbridge & Reitz 1975, "Average irregularity representation of a rough surface for ray reflection" (GGX).
- Burley 2012, "Physically-Based Shading at Disney", Appendix B (GTR, Generalized-Trowbridge-Reitz).
- Heitz 2014, "Understanding the masking-shadowing function in microfacet-based BRDFs", Eq. 72 (the
  projected-area identity ∫ ⟨ω·m⟩ D(m) dm = cos θ (1 + Λ(ω)) used for `lambda_gtr`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

_SQRT_PI = float(np.sqrt(np.pi))


def _pos(c):
    """(mask, safe) for a cosine: mask = c > 0, safe = c where positive else 1 (never 0 or negative)."""
    m = c > 0
    return m, jnp.where(m, c, 1.0)


def safe_pow(x, n):
    """x^n for x ≥ 0 as exp(n log x): 0 at x ≤ 0, no overflow for huge n (x ≤ 1), finite jvp in n and x."""
    m, xs = _pos(x)
    return jnp.where(m, jnp.exp(n * jnp.log(xs)), 0.0)


def _sin2(c):
    return jnp.maximum(0.0, 1.0 - c * c)


# below this |cos θ| every Λ is reported as +inf (G1 = 0 instead of < 1e-147), which keeps values and
# tangents finite in float64
_TINY_COS = 1e-150


# ----------------------------------------------------------------------------------------------- D


def d_phong(cos_h, n):
    """Blinn 1977 (Phong) distribution: D = (n + 2)/(2π) cos^n θh, normalised for ∫ D cos θh dω = 1."""
    cos_h = jnp.asarray(cos_h)
    return (n + 2.0) / (2.0 * jnp.pi) * safe_pow(cos_h, n)


def exp_neg_ratio(t, a2):
    """exp(−t/a2) for t ∈ [0, ∞], a2 > 0, with a tangent that stays finite where t is huge or inf (the
    value underflows to 0 there and the tangent is set to 0 instead of 0·inf)."""
    live = t < 745.0 * a2
    ts = jnp.where(live, t, 0.0)
    return jnp.where(live, jnp.exp(-ts / a2), 0.0)


def d_beckmann(cos_h, alpha):
    """Beckmann distribution (Walter et al. 2007, Eq. 25): D = exp(−tan²θh/α²) / (π α² cos⁴θh).

    Evaluated as exp(−tan²θh/α² − 4 ln cos θh)/(π α²) so that grazing half vectors give 0, not 0/0, and with
    the exponent guarded so that the tangent is 0 (not NaN) where D underflows.
    """
    cos_h = jnp.asarray(cos_h)
    m, c = _pos(cos_h)
    a2 = alpha * alpha
    tan2 = _sin2(c) / (c * c)
    e = -tan2 / a2 - 4.0 * jnp.log(c)
    live = m & (e > -745.0)
    t_s = jnp.where(live, tan2, 0.0)
    c_s = jnp.where(live, c, 1.0)
    return jnp.where(live, jnp.exp(-t_s / a2 - 4.0 * jnp.log(c_s)) / (jnp.pi * a2), 0.0)


def d_ggx(cos_h, alpha):
    """GGX / Trowbridge-Reitz distribution (Trowbridge & Reitz 1975; Walter et al. 2007, Eq. 33):
    D = α² / (π (cos²θh (α² − 1) + 1)²), the denominator evaluated as α² cos²θh + sin²θh (no cancellation)."""
    cos_h = jnp.asarray(cos_h)
    m, c = _pos(cos_h)
    a2 = alpha * alpha
    den = a2 * c * c + _sin2(c)
    return jnp.where(m, a2 / (jnp.pi * den * den), 0.0)


def _expm1_over_x(x):
    """(e^x − 1)/x with the removable singularity at 0 handled (Taylor series for |x| < 1e-3)."""
    small = jnp.abs(x) < 1e-3
    xs = jnp.where(small, 1.0, x)
    series = 1.0 + x * (1.0 / 2 + x * (1.0 / 6 + x * (1.0 / 24 + x / 120)))
    return jnp.where(small, series, jnp.expm1(xs) / xs)


def gtr_norm(alpha, gamma):
    """Normalisation constant c of GTR, D = c / (α² cos²θh + sin²θh)^γ (Burley 2012, App. B, Eq. 4–5).

    c = (γ − 1)(α² − 1) / (π (1 − (α²)^(1−γ))) for γ ≠ 1, and (α² − 1)/(π ln α²) for γ = 1. Both are the
    same expression written as c = φ(L)/(π φ((1 − γ)L)) with L = ln α² and φ(x) = (eᵡ − 1)/x, which is
    smooth through γ = 1 and α = 1 (where c = 1/π) and keeps its derivatives there.
    """
    L = 2.0 * jnp.log(alpha)
    return _expm1_over_x(L) / (jnp.pi * _expm1_over_x((1.0 - gamma) * L))


def d_gtr(cos_h, alpha, gamma):
    """Generalized-Trowbridge-Reitz (Burley 2012, App. B): D = c / (α² cos²θh + sin²θh)^γ, normalised for any
    γ (incl. γ = 1, the 'Berry' GTR1 of the clearcoat; γ = 2 is GGX). See `gtr_norm` for c."""
    cos_h = jnp.asarray(cos_h)
    m, c = _pos(cos_h)
    den = alpha * alpha * c * c + _sin2(c)
    return jnp.where(m, gtr_norm(alpha, gamma) * jnp.exp(-gamma * jnp.log(den)), 0.0)


# ----------------------------------------------------------------------------------------------- Λ


def lambda_ggx(cos_t, alpha):
    """Smith Λ of GGX (Walter et al. 2007, Eq. 34 rearranged; Heitz 2014, Eq. 86):
    Λ = (−1 + √(1 + α² tan²θ))/2, evaluated without cancellation as α² sin²θ / (2 cos θ (√(cos²θ + α² sin²θ)
    + cos θ)). +inf at cos θ = 0 (and for |cos θ| < 1e-150, where G1 < 1e-147); uses |cos θ|."""
    c0 = jnp.abs(jnp.asarray(cos_t))
    m = c0 > _TINY_COS
    c = jnp.where(m, c0, 1.0)
    s2 = _sin2(c)
    a2s2 = alpha * alpha * s2
    lam = a2s2 / (2.0 * c * (jnp.sqrt(c * c + a2s2) + c))
    return jnp.where(m, lam, jnp.inf)


def lambda_beckmann(cos_t, alpha):
    """Exact Smith Λ of Beckmann (Walter et al. 2007, Eq. 27 with G1 = 1/(1 + Λ); docs/models.md):
    Λ = (erf(a) − 1)/2 + exp(−a²)/(2a√π), a = 1/(α tan θ) = cos θ/(α sin θ).

    Λ = 0 at normal incidence (a = ∞), +inf at the horizon (a = 0; also for |cos θ| < 1e-150); uses |cos θ|.
    """
    c = jnp.abs(jnp.asarray(cos_t))
    s = jnp.sqrt(_sin2(c))
    ok = (c > _TINY_COS) & (s > 0)
    cs = jnp.where(ok, c, 1.0)
    ss = jnp.where(ok, s, 1.0)
    a = cs / (alpha * ss)
    lam = 0.5 * (jnp.exp(-a * a) / (a * _SQRT_PI) - jax.lax.erfc(a))
    lam = jnp.maximum(lam, 0.0)  # the difference of two tiny positives can round below 0 for large a
    return jnp.where(ok, lam, jnp.where(c > _TINY_COS, 0.0, jnp.inf))


def phong_alpha(n):
    """Beckmann roughness equivalent to a Phong exponent: α = √(2/(n + 2)) (Walter et al. 2007, §5.2)."""
    return jnp.sqrt(2.0 / (n + 2.0))


def lambda_phong(cos_t, n):
    """Smith Λ for the Phong distribution — an APPROXIMATION: the Phong distribution has no closed-form Λ;
    following Walter et al. 2007 (§5.2) we use the exact Beckmann Λ with α = √(2/(n + 2)) (D_Phong →
    D_Beckmann for large n). Against the exact Phong Λ (numerical, tests) G1 = 1/(1 + Λ) is off by up to 0.025
    at n = 10, 0.0025 at n = 100 and 1e-5 at n = 1000 (θ ≤ 85°)."""
    return lambda_beckmann(cos_t, phong_alpha(n))


# trapezoidal rule in τ for `lambda_gtr_numeric`: nodes τ_k = k h, k = 1..N (the integrand is 0 at τ = 0)
_GTR_N = 96
_GTR_TAIL = 36.0  # the integrand decays like e^(−τ) past the peak: e^(−36) ≈ 2e-16
_LN2 = float(np.log(2.0))


def lambda_gtr_numeric(cos_t, alpha, gamma):
    """Smith Λ of GTR for any γ, by a fixed 96-point trapezoidal rule (Trefethen & Weideman 2014).

    Start from Smith's Λ(ω) = (1/μ) ∫_μ^∞ (r − μ) P²(r) dr written with the radial slope density
    P22(r) = D(m) cos⁴θm, r = tan θm — equivalently the projected-area identity ∫ ⟨ω·m⟩ D(m) dm =
    cos θ (1 + Λ(ω)) (Heitz 2014, Eq. 72) with the azimuth of m integrated in closed form:

        Λ = (2/μ) ∫_μ^∞ P22(r) r (√(r² − μ²) − μ arccos(μ/r)) dr,   μ = cot θ,

    and substitute r = μ cosh τ (√(r² − μ²) = μ sinh τ, arccos(μ/r) = gd τ = arctan sinh τ):

        Λ = 2 c cos²θ sin²θ ∫₀^∞ cosh τ sinh τ (sinh τ − gd τ) (sin²θ + cos²θ cosh²τ)^{γ−2}
                                        (α² sin²θ + cos²θ cosh²τ)^{−γ} dτ,       c = `gtr_norm`(α, γ).

    The integrand is even in τ, analytic in the strip |Im τ| < π/2 for every α, γ, θ (the poles of P22 at
    r = ±iα, ±i map to Im τ = π/2) and decays like e^{−τ}, so the trapezoidal rule on [0, T] converges
    geometrically (error ~ e^{−π²/h}). T = acosh(max(1, α) tan θ) + 36 covers the peak and the tail; with 96
    steps h ≤ 0.5 up to θ = 89.99° at α = 1.5 (relative error < 1e-7; tested against the GGX closed form and
    direct integration). The sum is taken in log space (no overflow of cosh τ). Accuracy degrades only within
    ~1e-6 rad of grazing, where the true Λ → ∞; |cos θ| < 1e-150 returns +inf.
    """
    c0 = jnp.abs(jnp.asarray(cos_t))
    m = c0 > _TINY_COS
    c = jnp.where(m, c0, 0.5)
    s2 = _sin2(c)
    s = jnp.sqrt(s2)
    alpha = jnp.asarray(alpha)
    gamma = jnp.asarray(gamma)
    big = jnp.maximum(1.0, alpha) * s / c
    T = jax.lax.stop_gradient(jnp.arccosh(jnp.maximum(1.0, big)) + _GTR_TAIL)
    h = T / _GTR_N
    # node indices in h's dtype: a module-level NumPy constant is cached by JAX with the float width of its first
    # trace and breaks a later trace under another `jax.enable_x64` state (the renderer's float32 check)
    tau = h[..., None] * jnp.arange(1, _GTR_N + 1, dtype=h.dtype)
    e2 = jnp.exp(-2.0 * tau)
    log_ch = tau + jnp.log1p(e2) - _LN2
    log_sh = tau + jnp.log(-jnp.expm1(-2.0 * tau)) - _LN2
    inv_sh = 2.0 * jnp.exp(-tau) / -jnp.expm1(-2.0 * tau)
    ratio = 1.0 - jnp.arctan2(1.0, inv_sh) * inv_sh  # (sinh τ − gd τ)/sinh τ
    log_c2ch2 = 2.0 * (jnp.log(c)[..., None] + log_ch)
    g = gamma[..., None]
    ls2 = jnp.log(jnp.maximum(s2, 1e-300))[..., None]
    log_term = (g - 2.0) * jnp.logaddexp(ls2, log_c2ch2) - g * jnp.logaddexp(
        ls2 + 2.0 * jnp.log(alpha)[..., None], log_c2ch2
    )
    log_pref = jnp.log(2.0 * gtr_norm(alpha, gamma) * h) + 2.0 * jnp.log(c) + ls2[..., 0]
    lam = jnp.sum(jnp.exp(log_pref[..., None] + log_ch + 2.0 * log_sh + jnp.log(ratio) + log_term), axis=-1)
    lam = jnp.where(s2 > 0, lam, 0.0)
    return jnp.where(m, lam, jnp.inf)


def lambda_gtr(cos_t, alpha, gamma):
    """Smith Λ of GTR: closed form (= `lambda_ggx`) at γ = 2, otherwise `lambda_gtr_numeric`.

    There is no closed form for general γ. At γ = 2 the value is the GGX closed form while the tangent
    (w.r.t. α and γ) comes from the numerical rule, so derivatives in γ stay meaningful there.
    """
    num = lambda_gtr_numeric(cos_t, alpha, gamma)
    closed = jax.lax.stop_gradient(lambda_ggx(cos_t, alpha)) + (num - jax.lax.stop_gradient(num))
    closed = jnp.where(jnp.isfinite(num), closed, num)
    return jnp.where(jnp.asarray(gamma) == 2.0, closed, num)


# name -> (D(cos_h, *shape), Λ(cos_t, *shape)); the shape parameters, in order, are in NDF_PARAMS
NDFS = {
    "phong": (d_phong, lambda_phong),
    "beckmann": (d_beckmann, lambda_beckmann),
    "ggx": (d_ggx, lambda_ggx),
    "gtr": (d_gtr, lambda_gtr),
}
NDF_PARAMS = {"phong": ("n",), "beckmann": ("alpha",), "ggx": ("alpha",), "gtr": ("alpha", "gamma")}


# ==========================================================================================================
# Löw et al. 2012 ABC distribution (used by `low-microfacet`, brdffit/models/low.py)
#
# Löw, Kronander, Ynnerman, Unger 2012, "BRDF models for accurate and efficient rendering of glossy
# surfaces", ToG 31(1), Eq. 15: the microfacet distribution shaped like the ABC model of a surface's power
# spectrum, D ∝ (1 + B (1 − cos θh))^(−C). BBM's `ndf::low` (include/ndf/low.h) evaluates the unnormalised
# shape only (its scale A is a free parameter of the BRDF); `d_abc` below is the normalised NDF.
# ==========================================================================================================

_ABC_SERIES_B = 0.05  # below this B the normalisation is summed as a series (the closed form cancels)
_ABC_SERIES_TERMS = 14  # B^14 < 1e-18 for B < 0.05


def abc_shape(cos_h, b, c, sin2_h=None):
    """Unnormalised ABC shape S = (1 + B (1 − cos θh))^(−C) (Löw et al. 2012, Eq. 15 without A; BBM
    include/ndf/low.h), as exp(−C log1p(B (1 − cos θh))); 0 for cos θh ≤ 0. S = 1 at cos θh = 1.

    With `sin2_h` (sin²θh, e.g. h_x² + h_y² of a unit half vector) 1 − cos θh is taken as sin²θh/(1 + cos θh),
    which keeps its relative accuracy near the peak (1 − cos θh itself cancels there, and with B up to 1e8
    that error would reach S)."""
    cos_h = jnp.asarray(cos_h)
    m, ch = _pos(cos_h)
    x = 1.0 - ch if sin2_h is None else jnp.asarray(sin2_h) / (1.0 + ch)
    return jnp.where(m, jnp.exp(-c * jnp.log1p(b * x)), 0.0)


def abc_norm(b, c):
    """N = ∫ S(θh) cos θh dωh over the hemisphere, so that `d_abc` = S/N has unit projected area.

    With μ = cos θh and t = 1 + B (1 − μ): N = 2π ∫₀¹ (1 + B(1 − μ))^(−C) μ dμ
    = (2π/B²) [(1 + B) ∫₁^{1+B} t^(−C) dt − ∫₁^{1+B} t^(1−C) dt]
    = (2π L/B²) [(1 + B) φ((1 − C) L) − φ((2 − C) L)],  L = ln(1 + B), φ(x) = (eˣ − 1)/x,
    smooth through C = 1 and C = 2. For B < 0.05 the bracket cancels, and N is summed as the binomial series
    N = 2π Σ_k (−C choose k) B^k / ((k + 1)(k + 2)) (14 terms) instead. N → π as B → 0 (a flat S = 1).
    """
    b = jnp.asarray(b, dtype=jnp.float64)
    c = jnp.asarray(c, dtype=jnp.float64)
    small = b < _ABC_SERIES_B
    bl = jnp.where(small, 1.0, b)
    L = jnp.log1p(bl)
    closed = 2.0 * jnp.pi * L / (bl * bl) * ((1.0 + bl) * _expm1_over_x((1.0 - c) * L) - _expm1_over_x((2.0 - c) * L))
    bs = jnp.where(small, b, 0.0)
    term = jnp.ones_like(bs * c)  # (−C choose k) B^k, k = 0
    total = term / 2.0
    for k in range(1, _ABC_SERIES_TERMS):
        term = term * (-c - (k - 1)) / k * bs
        total = total + term / ((k + 1) * (k + 2))
    return jnp.where(small, 2.0 * jnp.pi * total, closed)


def d_abc(cos_h, b, c):
    """Normalised ABC distribution D = S/N (∫ D cos θh dω = 1): S = `abc_shape`, N = `abc_norm`. Löw et al.
    do not give a Smith Λ for it (their model uses the V-groove G), so none is defined here."""
    return abc_shape(cos_h, b, c) / abc_norm(b, c)
