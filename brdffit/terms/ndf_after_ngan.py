"""Microfacet distributions after Ngan et al. 2005, with their normalisation and Smith Λ: Student-t
(Ribardière et al. 2017), exponential power (Holzschuch & Pacanowski 2017), shifted gamma (Bagher et al. 2012).

Conventions as `brdffit.terms.ndf` (D a function of cos θh, ∫ D cos θh dω = 1, 0 for cos θh ≤ 0; Λ a function
of cos θ, 0 at normal incidence, +inf at the horizon; safe under jax.jvp/grad). The forms are those of the BSDF
benchmark (bsdfbenchmark/bbm) files include/ndf/{studentt,epd,sgd}.h, transcribed from the maths; see
docs/models.md, "Models after Ngan".
"""

from __future__ import annotations

import contextlib
import contextvars
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import betainc as _betainc
from jax.scipy.special import gammaincc as _gammaincc
from jax.scipy.special import gammaln as _gammaln

from brdffit.terms.ndf import _LN2, _TINY_COS, _expm1_over_x, _pos, _sin2, safe_pow

# ------------------------------------------------------------------------------- Student-t (Ribardière 2017)


def d_student_t(cos_h, alpha, gamma):
    """Student-t distribution of slopes (Ribardière, Bringier, Meneveaux, Simonot 2017, "STD: Student's
    t-Distribution of Slopes for Microfacet Based BSDFs", CGF 36(2); isotropic form of BBM
    include/ndf/studentt.h):

        D = 1 / (π α² cos⁴θh (1 + tan²θh / ((γ − 1) α²))^γ),   γ > 1,

    normalised (∫ D cos θh dω = 1 for every γ > 1); γ = 2 is GGX, γ → ∞ Beckmann. Written as
    ((γ−1)α²)^γ cos^{2γ−4}θh / (π α² ((γ−1)α² cos²θh + sin²θh)^γ) in log space (no overflow at grazing)."""
    cos_h = jnp.asarray(cos_h)
    m, c = _pos(cos_h)
    q = (gamma - 1.0) * alpha * alpha
    den = q * c * c + _sin2(c)
    logd = gamma * jnp.log(q) + (2.0 * gamma - 4.0) * jnp.log(c) - gamma * jnp.log(den)
    logd = logd - jnp.log(jnp.pi * alpha * alpha)
    return jnp.where(m, jnp.exp(logd), 0.0)


_FD_STEP = 1e-5


@jax.custom_jvp
def _betainc_half(a, x):
    """Regularised incomplete beta I_x(a, 1/2), differentiable in a (JAX's betainc is differentiable in x
    only): the a-tangent is a central difference with step 1e-5·max(1, a) (relative accuracy ~1e-9 in
    float64), the x-tangent the exact x^{a−1}(1−x)^{−1/2}/B(a, 1/2)."""
    return _betainc(a, 0.5, x)


@_betainc_half.defjvp
def _betainc_half_jvp(primals, tangents):
    a, x = primals
    da, dx = tangents
    v = _betainc(a, 0.5, x)
    h = _FD_STEP * jnp.maximum(1.0, a)
    d_a = (_betainc(a + h, 0.5, x) - _betainc(a - h, 0.5, x)) / (2.0 * h)
    inside = (x > 0) & (x < 1)
    xs = jnp.where(inside, x, 0.5)
    log_beta = _gammaln(a) + _gammaln(0.5) - _gammaln(a + 0.5)
    d_x = jnp.where(inside, jnp.exp((a - 1.0) * jnp.log(xs) - 0.5 * jnp.log1p(-xs) - log_beta), 0.0)
    return v, d_a * da + d_x * dx


def _lambda_student_t_nu(log_nu, gamma):
    """Λ of `lambda_student_t` at α = 1 as a function of ln ν, ν = cot θ (its scale: Λ(θ; α) = Λ1(cot θ/α)):
    with ln b = ln ν − ½ ln(γ − 1), x = 1/(1 + b²) = sigmoid(−2 ln b)."""
    log_b = log_nu - 0.5 * jnp.log(gamma - 1.0)
    x = jax.nn.sigmoid(-2.0 * log_b)
    log_x = -jax.nn.softplus(2.0 * log_b)
    log_a = jnp.log(gamma - 1.0) + _gammaln(gamma - 0.5) - _gammaln(gamma)
    log_a = log_a - 0.5 * jnp.log(jnp.pi) - jnp.log(2.0 * gamma - 3.0)
    first = jnp.exp(log_a + (gamma - 1.5) * log_x - log_b)
    return jnp.maximum(first - 0.5 * _betainc_half(gamma - 1.0, x), 0.0)


def lambda_student_t(cos_t, alpha, gamma):
    """Exact Smith Λ of the Student-t distribution (γ > 3/2), in closed form with the incomplete beta function.

    Smith's Λ = (1/μ) ∫_μ^∞ (q − μ) P2(q) dq, μ = cot θ, with the 1D slope marginal of `d_student_t`
    P2(q) = √((γ−1)/π) Γ(γ−½)/(Γ(γ) α) (1 + q²/((γ−1)α²))^{½−γ}. With b = μ/(α√(γ−1)) and x = 1/(1 + b²):

        Λ = (γ − 1) Γ(γ − ½) / (√π Γ(γ) (2γ − 3)) · x^{γ−3/2} / b  −  ½ I_x(γ − 1, ½),

    I_x the regularised incomplete beta function. This is Ribardière et al. 2017's Eq. 13 with their S1
    (Eq. 14) and the integral S2 (Eq. 15) evaluated exactly instead of by their fitted rational approximation
    (Eqs. 22–23, which BBM include/ndf/studentt.h uses). Λ = 0 at normal incidence, +inf at the horizon
    (|cos θ| < 1e-150); uses |cos θ|. For scalar α, γ (every fit and render) it is interpolated from a table of
    ln(1 + Λ) over ln(cot θ/α) built for those params (`tabulated_lambda`), else evaluated per element."""
    return _scaled_lambda(cos_t, alpha, gamma, _lambda_student_t_nu, _x_hi_student_t, 2 * TABLE_NODES)


def _x_hi_student_t(gamma):
    """ln ν beyond which the Student-t Λ1 is below ~1e-17, the end of its table: its tail is
    Λ1 ~ (ν/√(γ−1))^{2−2γ}, so x_hi = ½ ln(γ − 1) + 17 ln 10/(2γ − 2), at most 30 (ν = 1e13; θ < 1e-13 α)."""
    return jnp.minimum(30.0, 0.5 * jnp.log(gamma - 1.0) + 17.0 * math.log(10.0) / (2.0 * gamma - 2.0))


# ----------------------------------------------------------------- Λ tabulated per parameter set

#: Nodes of a Λ table (`tabulated_lambda`), uniform in x = ln ν from ln 1e-6 to the distribution's x_hi: the EPD
#: uses this many (each node is a 256-point quadrature), the Student-t twice as many (its span is longer).
TABLE_NODES = 4096
_X_LO = math.log(1e-6)
#: the fewest nodes a coarse table (`coarse_tables`) is built with
MIN_COARSE_NODES = 64
_NODE_DIVISOR = contextvars.ContextVar("brdffit_lambda_table_divisor", default=1)


@contextlib.contextmanager
def coarse_tables(divisor: int):
    """Trace-time setting: Λ tables of code traced inside the block get 1/`divisor` of their nodes (at least
    `MIN_COARSE_NODES`). The fitter's start grid and coarse LM runs only rank and seed starts, so they trace
    their costs under it (brdffit.fit.engine, docs/fitting.md); the polish and every reported number use the full
    tables. Cubic interpolation error scales as h⁴: 1/8 of the nodes gives ≲ 1e-7 relative on 1 + Λ, 1/32 ≲ 3e-5
    (tests/test_models_post_ngan.py). It acts when a function is traced, so it must enclose the tracing (inside
    a `jax.jit`-ed function, around the call of the traced code), not a call of an already compiled one."""
    token = _NODE_DIVISOR.set(int(divisor))
    try:
        yield
    finally:
        _NODE_DIVISOR.reset(token)


def table_nodes(nodes: int) -> int:
    """The node count a table of `nodes` nodes gets under the current `coarse_tables` setting."""
    d = _NODE_DIVISOR.get()
    return nodes if d <= 1 else max(nodes // d, MIN_COARSE_NODES)


def _log_cot(c):
    """ln cot θ of cosines c ∈ (0, 1] (+inf at θ = 0)."""
    s2 = _sin2(c)
    ok = s2 > 0
    return jnp.where(ok, jnp.log(c) - 0.5 * jnp.log(jnp.where(ok, s2, 1.0)), jnp.inf)


def tabulated_lambda(lam_nu, shape, x_hi, x, n: int = TABLE_NODES):
    """Λ1 at x = ln ν (any shape) from a table of y = ln(1 + Λ1) at n points uniform in
    [ln 1e-6, x_hi], built here from the exact `lam_nu(ln ν, shape)`: a cubic through the four nodes around x
    (Lagrange), Λ = expm1(y).

    For a Smith Λ of an isotropic slope distribution of scale s, Λ(θ) = Λ1(cot θ / s) (Λ1 the unit-scale one),
    so one table per parameter set serves every direction — the fitter evaluates Λ at ~2·10⁶ directions per
    step, the table at a few thousand nodes. Interpolating ln(1 + Λ) bounds the relative error of 1 + Λ (hence of
    G1 = 1/(1 + Λ)) by the interpolation error, which is below ~3e-11 over the models' parameter ranges
    (tests/test_models_post_ngan.py). Outside the table: for x > x_hi, Λ = 0 (Λ1(e^{x_hi}) < 1e-16); for
    ν < 1e-6, Smith's expansion Λ = M1/ν − ½ + O(ν) with M1 = ν0 (Λ1(ν0) + ½) from the first node
    (relative error O(ν0²) for a slope density smooth at 0). Differentiable in x and in the shape (the node
    positions are constants: x_hi carries no derivative)."""
    h = (x_hi - _X_LO) / (n - 1)
    nodes = _X_LO + h * jnp.arange(n, dtype=jnp.result_type(h))
    y = jnp.log1p(lam_nu(nodes, shape))
    t = (x - _X_LO) / h
    fin = jnp.isfinite(t)
    t = jnp.where(fin, t, 0.0)
    j = jnp.clip(jnp.floor(t), 1, n - 3)
    s_ = t - j
    j = j.astype(jnp.int32)
    y0, y1, y2, y3 = (y[j + k] for k in (-1, 0, 1, 2))
    yi = (-s_ * (s_ - 1.0) * (s_ - 2.0) / 6.0 * y0 + (s_ + 1.0) * (s_ - 1.0) * (s_ - 2.0) / 2.0 * y1
          - (s_ + 1.0) * s_ * (s_ - 2.0) / 2.0 * y2 + (s_ + 1.0) * s_ * (s_ - 1.0) / 6.0 * y3)
    lam = jnp.expm1(jnp.maximum(yi, 0.0))
    nu0 = jnp.exp(nodes[0])
    m1 = nu0 * (jnp.expm1(y[0]) + 0.5)
    below = t < 0.0
    nu = jnp.exp(jnp.where(below & fin, x, 0.0))
    lam = jnp.where(below, m1 / nu - 0.5, lam)
    return jnp.where(fin & (t <= n - 1), lam, 0.0)


def _scaled_lambda(cos_t, scale, shape, lam_nu, x_hi_fn, nodes):
    """Λ(|cos θ|) of a distribution with Λ(θ) = Λ1(cot θ/scale; shape): `tabulated_lambda` for scalar params,
    else `lam_nu` per element; 0 at normal incidence, +inf at the horizon (|cos θ| < 1e-150)."""
    c0 = jnp.abs(jnp.asarray(cos_t))
    m = c0 > _TINY_COS
    c = jnp.where(m, c0, 0.5)
    x = _log_cot(c) - jnp.log(scale)
    if jnp.ndim(scale) == 0 and jnp.ndim(shape) == 0:
        lam = tabulated_lambda(lam_nu, shape, jax.lax.stop_gradient(x_hi_fn(shape)), x, table_nodes(nodes))
    else:
        normal = ~jnp.isfinite(x)
        lam = jnp.where(normal, 0.0, lam_nu(jnp.where(normal, 0.0, x), shape))
    return jnp.where(m, lam, jnp.inf)


# --------------------------------------------------------------- radial Smith Λ by quadrature (EPD, SGD)

_RAD_N = 256


def _lambda_radial_mu(log_mu, log_p22, r_max):
    """Smith Λ of an isotropic slope density P22(r) (r = tan θm, ∫ P22 d²slope = 1) at μ = cot θ = e^{log_mu}
    (finite), by a fixed 256-point trapezoidal rule — the same integral as `lambda_gtr_numeric`:

        Λ = (2/μ) ∫_μ^∞ P22(r) r (√(r² − μ²) − μ arccos(μ/r)) dr
          = 2 μ² ∫₀^T P22(μ cosh τ) cosh τ sinh τ (sinh τ − gd τ) dτ,

    `log_p22(log r)` gives log P22 (broadcasting against log_mu[..., None]), and T = acosh(max(1, r_max/μ)),
    r_max the slope beyond which P22 r³ is negligible (< e^{-60} relative), so that the rule covers the whole
    support at uniform step T/256. The integrand is analytic in τ, which makes the rule converge
    geometrically; accuracy is tested against adaptive quadrature (tests/test_models_post_ngan.py)."""
    ratio_max = jnp.exp(jnp.log(r_max) - log_mu)
    T = jax.lax.stop_gradient(jnp.maximum(jnp.arccosh(jnp.maximum(1.0, ratio_max)), 1e-2))
    h = T / _RAD_N
    # the node indices in h's dtype (a module-level NumPy constant is cached by JAX with the float width of the
    # first trace, which breaks a trace under a different `jax.enable_x64` state: the renderer's float32 check)
    tau = h[..., None] * jnp.arange(1, _RAD_N + 1, dtype=h.dtype)
    log_ch = tau + jnp.log1p(jnp.exp(-2.0 * tau)) - _LN2
    log_sh = tau + jnp.log(-jnp.expm1(-2.0 * tau)) - _LN2
    inv_sh = 2.0 * jnp.exp(-tau) / -jnp.expm1(-2.0 * tau)
    ratio = 1.0 - jnp.arctan2(1.0, inv_sh) * inv_sh  # (sinh τ − gd τ)/sinh τ
    log_r = log_mu[..., None] + log_ch
    terms = jnp.exp(log_p22(log_r) + log_ch + 2.0 * log_sh + jnp.log(ratio))
    return 2.0 * jnp.exp(2.0 * log_mu) * h * jnp.sum(terms, axis=-1)


def _lambda_radial(cos_t, log_p22, r_max):
    """`_lambda_radial_mu` at μ = cot θ of cosines: 0 at normal incidence, +inf at the horizon
    (|cos θ| < 1e-150); uses |cos θ|."""
    c0 = jnp.abs(jnp.asarray(cos_t))
    m = c0 > _TINY_COS
    c = jnp.where(m, c0, 0.5)
    log_mu = _log_cot(c)
    sz = jnp.isfinite(log_mu)  # sin θ > 0
    lam = _lambda_radial_mu(jnp.where(sz, log_mu, 0.0), log_p22, r_max)
    lam = jnp.where(sz, lam, 0.0)
    return jnp.where(m, lam, jnp.inf)


# ------------------------------------------------------------- exponential power (Holzschuch & Pacanowski)


def epd_norm(beta, p):
    """Normalisation of the EPD: p / (π Γ(1/p) β²) (Holzschuch & Pacanowski 2017, Eqs. 34–35)."""
    return jnp.exp(jnp.log(p) - jnp.log(jnp.pi) - _gammaln(1.0 / p) - 2.0 * jnp.log(beta))


def d_epd(cos_h, beta, p, tan2=None):
    """Exponential power distribution of slopes (Holzschuch & Pacanowski 2017, "A two-scale microfacet
    reflectance model combining reflection and diffraction", ToG 36(4), Eqs. 34–35; BBM include/ndf/epd.h):

        D = p / (π Γ(1/p) β²) · exp(−(tan²θh / β²)^p) / cos⁴θh,

    normalised for every p > 0 (p = 1 is Beckmann with α = β). β is the roughness, p the kurtosis.
    `tan2` (optional, same shape as cos_h): tan²θh computed from the half vector's components,
    (hx² + hy²)/hz² — for p < 1 the slope of t^p at t = 0 is infinite, and tan²θh = (1 − cos²θh)/cos²θh from
    a cosine rounded to 1 − 1e-16 would put a relative error of ~1e-7 on D at the peak."""
    cos_h = jnp.asarray(cos_h)
    m, c = _pos(cos_h)
    t2 = _sin2(c) / (c * c) if tan2 is None else jnp.where(m, tan2, 0.0)
    w = safe_pow(t2 / (beta * beta), p)
    e = -w - 4.0 * jnp.log(c)
    live = m & (e > -745.0)
    es = jnp.where(live, e, 0.0)
    return jnp.where(live, epd_norm(beta, p) * jnp.exp(es), 0.0)


def _lambda_epd_nu(log_nu, p):
    """Λ of the EPD at β = 1 as a function of ln ν, ν = cot θ (Λ(θ; β) = Λ1(cot θ/β)): `_lambda_radial_mu` with
    P22(r) = p/(π Γ(1/p)) exp(−r^{2p}) and r_max = 60^{1/(2p)}."""
    pp = jnp.asarray(p)[..., None]
    log_norm = jnp.log(epd_norm(1.0, pp))

    def log_p22(log_r):
        return log_norm - jnp.exp(2.0 * pp * log_r)

    return _lambda_radial_mu(log_nu, log_p22, jnp.exp(math.log(60.0) / (2.0 * jnp.asarray(p))))


def _x_hi_epd(p):
    """ln ν beyond which the EPD's Λ1 vanishes (ν > r_max = 60^{1/(2p)}, the quadrature's support)."""
    return math.log(60.0) / (2.0 * p) + 0.05


def lambda_epd(cos_t, beta, p):
    """Smith Λ of the EPD: Λ1(cot θ/β; p) (the EPD's slopes scale with β), Λ1 by `_lambda_radial_mu` with
    P22(r) = p/(π Γ(1/p)) exp(−r^{2p}) and r_max = 60^{1/(2p)}. There is no closed form (Holzschuch &
    Pacanowski 2017 tabulate G1, which BBM include/ndf/epd.h interpolates); this is the exact Smith Λ of Heitz
    2014, Eq. 72, to quadrature accuracy — for scalar β, p (every fit and render) interpolated from a table of
    ln(1 + Λ1) built for that p (`tabulated_lambda`), else evaluated per element."""
    return _scaled_lambda(cos_t, beta, p, _lambda_epd_nu, _x_hi_epd, TABLE_NODES)


# ------------------------------------------------------------------ shifted gamma (Bagher et al. 2012)


def _upper_gamma_off_zero(a, x):
    """Γ(a, x) for a ∈ (−1, ∞) \\ {0}: Q(a, x) Γ(a) for a > 0, and for a < 0 the recurrence
    Γ(a, x) = (Γ(a + 1, x) − x^a e^{−x}) / a (DLMF 8.8.2)."""
    pos = a > 0
    ap = jnp.where(pos, a, 1.0)
    an = jnp.where(pos, -0.5, a)
    g_pos = _gammaincc(ap, x) * jnp.exp(_gammaln(ap))
    g1 = _gammaincc(an + 1.0, x) * jnp.exp(_gammaln(an + 1.0))
    g_neg = (g1 - jnp.exp(an * jnp.log(x) - x)) / an
    return jnp.where(pos, g_pos, g_neg)


_EULER_GAMMA = 0.5772156649015329
# ζ(k)/k for k = 2..24: ln Γ(1 + a) = −γ a + Σ_{k≥2} (−1)^k ζ(k) a^k / k for |a| < 1 (Abramowitz & Stegun 6.1.33)


def _zeta(k: int, n: int = 1000) -> float:
    """Riemann ζ(k), k ≥ 2: Σ_{m < n} m^−k plus the Euler–Maclaurin tail Σ_{m ≥ n} ≈ n^{1−k}/(k−1) + n^−k/2
    + k n^{−k−1}/12 − k(k+1)(k+2) n^{−k−3}/720 (Abramowitz & Stegun 23.1.30), exact to rounding for n = 1000
    (tests/test_models_post_ngan.py compares it with scipy)."""
    m = np.arange(n - 1, 0, -1, dtype=np.float64)  # small terms first
    tail = n ** (1.0 - k) / (k - 1) + 0.5 * n ** (-k) + k * n ** (-k - 1.0) / 12 - k * (k + 1) * (k + 2) * n ** (
        -k - 3.0) / 720
    return float(np.sum(m ** (-float(k))) + tail)


_ZETA_OVER_K = tuple(_zeta(k) / k for k in range(2, 25))
_SMALL_A = 0.05
_SERIES_N = 30


def _upper_gamma_small_a(a, x):
    """Γ(a, x) for |a| < 0.05 and 0 < x ≤ 1, smooth through a = 0 (where it is E1(x)):

        Γ(a, x) = (Γ(1 + a) − 1)/a − (x^a − 1)/a − x^a Σ_{n≥1} (−x)^n / (n! (a + n))

    (Γ(a) − γ(a, x) with the series of γ(a, x), DLMF 8.7.1, and Γ(a) = Γ(1 + a)/a). The two 0/0 ratios are
    written as expm1(t)/t · t/a, with ln Γ(1 + a)/a from its Taylor series (A&S 6.1.33), so nothing cancels."""
    lg_a = jnp.full_like(a, -_EULER_GAMMA)  # ln Γ(1 + a) / a
    term = a  # (−1)^k a^{k−1} at k = 2
    for zk in _ZETA_OVER_K:
        lg_a = lg_a + term * zk
        term = -term * a
    lx = jnp.log(x)
    part1 = _expm1_over_x(a * lg_a) * lg_a
    part2 = _expm1_over_x(a * lx) * lx
    series = 0.0
    fact = 1.0
    for n in range(1, _SERIES_N + 1):
        fact = fact * n
        series = series + (-x) ** n / (fact * (a + n))
    return part1 - part2 - jnp.exp(a * lx) * series


def _log_upper_gamma(a, x):
    """log Γ(a, x) (upper incomplete gamma) for 0 < x ≤ 1 and a > −1, differentiable in a and x:
    `_upper_gamma_small_a` for |a| < 0.05 (no cancellation at a = 0), else `_upper_gamma_off_zero`.
    Tested against adaptive quadrature (tests/test_models_post_ngan.py)."""
    near = jnp.abs(a) < _SMALL_A
    af = jnp.where(near, 0.5, a)
    an = jnp.where(near, a, 0.0)
    return jnp.log(jnp.where(near, _upper_gamma_small_a(an, x), _upper_gamma_off_zero(af, x)))


def sgd_norm(alpha, p):
    """Normalisation K of the shifted gamma distribution: K = 1 / (α Γ(1 − p, α)), Γ the upper incomplete gamma
    function — ∫ D cos θh dω = K α Γ(1 − p, α) for the D of `d_sgd` (substitute u = α + tan²θh/α). Bagher et
    al. 2012 (§4) normalise D by K; the K of their published fits (../shared/data/published_fits/bagher_sgd.fit)
    equals this to the precision printed (tested)."""
    return jnp.exp(-jnp.log(alpha) - _log_upper_gamma(1.0 - p, alpha))


def d_sgd(cos_h, alpha, p):
    """Shifted gamma distribution (Bagher, Soler, Holzschuch 2012, "Accurate fitting of measured reflectances
    using a Shifted Gamma micro-facet distribution", CGF 31(4), §4; BBM include/ndf/sgd.h):

        D = K P22(tan²θh) / (π cos⁴θh),   P22(t) = exp(−(α + t/α)) / (α + t/α)^p,   K = `sgd_norm`(α, p),

    normalised (∫ D cos θh dω = 1) for α > 0 and any p (the tail is exponential)."""
    cos_h = jnp.asarray(cos_h)
    m, c = _pos(cos_h)
    u = alpha + _sin2(c) / (c * c * alpha)
    e = -u - p * jnp.log(u) - 4.0 * jnp.log(c)
    live = m & (e > -745.0)
    es = jnp.where(live, e, 0.0)
    return jnp.where(live, sgd_norm(alpha, p) / jnp.pi * jnp.exp(es), 0.0)


def lambda_sgd(cos_t, alpha, p):
    """Exact Smith Λ of the SGD by `_lambda_radial` with P22(r) = (K/π) e^{−u} u^{−p}, u = α + r²/α, and
    r_max = √(α (α + 80 + 2|p|)). Bagher et al. 2012 do not give Λ in closed form (their model uses a fitted
    G1, see `brdffit.models.sgd`); this is the Smith Λ of Heitz 2014, Eq. 72, to quadrature accuracy."""
    alpha = jnp.asarray(alpha)[..., None]
    pp = jnp.asarray(p)[..., None]
    log_k = jnp.log(sgd_norm(alpha, pp) / jnp.pi)

    def log_p22(log_r):
        u = alpha + jnp.exp(2.0 * log_r) / alpha
        return log_k - u - pp * jnp.log(u)

    r_max = jnp.sqrt(alpha[..., 0] * (alpha[..., 0] + 80.0 + 2.0 * jnp.abs(pp[..., 0])))
    return _lambda_radial(cos_t, log_p22, r_max)


# name -> (D, Λ) and the shape-parameter names, as `brdffit.terms.ndf.NDFS` / `NDF_PARAMS` (the microfacet family
# merges both tables)
NDFS = {"student-t": (d_student_t, lambda_student_t)}
NDF_PARAMS = {"student-t": ("alpha", "gamma")}
