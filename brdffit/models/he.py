"""He–Torrance–Sillion–Greenberg 1991 BRDF (`he`), directional-diffuse term, as the Ngan et al. 2005 fits use it.

X. D. He, K. E. Torrance, F. X. Sillion, D. P. Greenberg, "A Comprehensive Physical Model for Light
Reflection", SIGGRAPH 1991. The equations are those of BBM's `NganHe` (bsdfbenchmark, `he.h` with
`fresnel::cook`, `he_eq25::Errata`, `he_eq78::Westin`, 4 Newton steps, 64 Taylor terms, adaptive stop,
rough threshold 18), written out in `../shared/HE_MODEL.md`; the He'91 equation numbers below are the ones
quoted there (from BBM/Westin comments). Per channel c (λ = 0.645, 0.526, 0.444 µm for R, G, B):

    f_c = kd_c/π + ks_c · f_dd,c,     f_dd,c = F · S · G · D_c / (π cosθi cosθo)          (Eq. 71, ρ_dd)

with v = wi + wo, v_xy² = (ix+ox)² + (iy+oy)², v_z = iz + oz, c = |v|/2 = wi·h and

* S = S1(wi) S1(wo), S1 = (1 − ½erfc a)/(1 + Λ(a)), Λ(a) = e^{−a²}/(2√π a) − ½erfc(a), a = τ cotθ/(2σ0)
  (Eqs. 24–25 with the e^{−a²} erratum; Smith's Beckmann shadowing of slope m0 = 2σ0/τ; uses σ0);
* σ = σ0/√(1 + x²), x e^{x²/2} = (K(θi) + K(θo))/√(8π), K(θ) = tanθ erfc(τ/(2σ0 tanθ)), solved by exactly
  4 Newton steps from x0 = f0 (f0 ≤ 1) or √(2 ln f0) (Eqs. 80–83);
* G = (|v|²/v_z)² = 2(1 + wi·wo)/cos²θh (Eq. 76, closed form; see "Deviations");
* F = Cook & Torrance 1982 unpolarised dielectric Fresnel at c with real η:
  g_F = √(η² − 1 + c²), F = ½ ((g_F − c)/(g_F + c))² [1 + ((c(g_F + c) − 1)/(c(g_F − c) + 1))²];
* D_c = N_c [(1 − w) T_c + w R_c] (Eqs. 78–79, Westin's form of the exponent), with
  g_c = [2πσ(cosθi + cosθo)/λ_c]², N_c = π²τ²/(4λ_c²), E_c = π²τ²v_xy²/λ_c², ĝ = min_c g_c,
  T_c = Σ_{m=1}^{M} e^{−g_c − E_c/m} g_c^m/(m!·m) (Beckmann 1963 series without its m = 0 specular term),
  M = 64 or the first m with min_c t_m < ε and min_c t_m < min_c t_{m−1} (t_0 = 0, ε = 2.22e−16; the
  triggering term included; computed only for ĝ ≤ 19), R_c = e^{−E_c/g_c}/g_c (Beckmann 1963 §5.3 rough
  limit, only for ĝ > 18), w = clamp(ĝ − 18, 0, 1). All channels switch branch together (on ĝ = g_R).

In the rough regime (ĝ > 19) λ drops out and f_dd = F S D_B(m)/(4 cosθi cosθo) with the Beckmann NDF
D_B(m) = exp(−tan²θh/m²)/(π m² cos⁴θh), m = 2σ/τ (σ effective): Cook–Torrance with He's S and Cook's F.

Deviations from the paper (all as in BBM / the published fits, except the G item):

* **No specular spike**: the coherent term ρ_sp (Eqs. 70, 73–74, weight e^{−g}) is omitted, not turned into
  a lobe, so a mirror-smooth surface (σ0 → 0) has f_dd → 0. The uniform-diffuse ρ_ud is the separate kd/π.
* **Real η, Cook Fresnel** instead of the complex-index Eq. 75.
* **G in closed form.** BBM evaluates Eq. 76 through the s, p polarisation frames, which is 0/0 (NaN) at
  θi = 0 or θo = 0, and it sets G = 1 inside the retro-reflection cone (1 − (wi·wo)²)² ≤ ε (about 1.2e−4 rad
  around wi = wo in double), where the true limit is 4/cos²θ. Here G = |v|⁴/v_z², the identity BBM's form
  reduces to everywhere else, so values differ from BBM only at those degenerate points (≥ 4× more
  backscatter than BBM inside the cone, finite instead of NaN at normal incidence).

Numerics: float64 throughout; batched, no Python loops over samples.

* Prepared geometry. `prepare(wi, wo)` computes once per set of directions every per-pair term that does not
  depend on (σ0, τ, η) — cotθi, cotθo, c = wi·h, G, 1/(π cosθi cosθo), a bound on ln of their product, v_z²,
  v_xy² — as a `PreparedPairs` pytree, padded to whole blocks of `BLOCK` pairs; `lobe_prepared(shape, geom)`
  evaluates the lobe from it (`lax.map` over the blocks, so every block works on cache-resident arrays).
  `he_dd` and the model's lobe are `lobe_prepared` on `prepare(wi, wo)`.
* Factorisation. σ0 and τ enter S1 and K (Eqs. 24–25, 82), hence x and the effective σ, only through
  r = τ/(2σ0): a = r cotθ. In the rough regime N_c R_c = y/(4 v_z²) e^{−y v_xy²/v_z²}, y = τ²/(4σ²), is the
  same in every channel and is formed once.
* Series (ĝ ≤ 19). Summed only for the pairs that use it (above the horizon, some term not underflowing, and
  not truncated, below): they are packed, in order, into chunks of `CHUNK` pairs, and each chunk runs a
  `lax.while_loop` over m that exits once every pair in it has met BBM's stop rule (at most 64 terms); the
  terms are formed with the same operations as a fixed 64-term loop. A block without such pairs (the rough
  regime of most fits) does no series work.
* Truncation, with a stated bound. With F ≤ 1, S ≤ 1 and e^{−E/m} ≤ e^{−E/64} (m ≤ 64), the series part of
  f_dd,c is at most G/(π cosθi cosθo) · N_c · e^{−E_c/64}; where that bound is below `TRUNC` (1e−30 1/sr per
  unit ks) in every channel the series is not summed, so such values are 0 (or, in the blend zone, only the
  rough part), an absolute error below TRUNC. Elsewhere values equal the untruncated ones to rounding.
* Derivatives. `lobe_prepared` has a custom forward-mode rule with hand-written partials ∂f/∂σ0, ∂f/∂τ,
  ∂f/∂η (through r for S and x: dS1/da, dK/da = −2e^{−a²}/√π, the 4 Newton steps differentiated step by step;
  dT = (U − T) dg − V dE for the series, U = Σ (m/g) t_m, V = Σ t_m/m summed in the same loop); they are
  formed once per evaluation whatever the number of tangents (the fitter's 3, `varpro.value_and_tangents`),
  and the tangent is linear in them, so reverse mode works too. They are finite everywhere above the horizon:
  every branch that would be inf/NaN where it is not selected (cot θ = ∞ at θ = 0, erfc of large arguments,
  g^m/m! overflow when ĝ > 19, 1/g when ĝ ≤ 18, √ln f0 at f0 ≤ 1) is fed safe inputs ("double where").
* One pair at a time under `jax.vmap` (the renderer shades per ray): `he_dd` of a single pair carries a
  batching rule (`jax.custom_batching.custom_vmap`) that evaluates the vmapped batch as one array call, so the
  series is packed across the batch (not run for every ray, which made He's sphere renders ≈ 2× slower); its
  derivatives are those of the array form.
* Cosines are floored at 1e−100 inside the formulas (f_dd is continuous as z → 0⁺, so only directions with
  0 < z < 1e−100 see the floor); f_dd is exactly 0 when z(wi) ≤ 0 or z(wo) ≤ 0. XLA on CPU flushes subnormals
  to zero; this changes the adaptive stop (hence values) only where every channel's series terms are
  subnormal, i.e. for lobe values below about 1e−250.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
from jax.custom_batching import custom_vmap
from jax.custom_derivatives import SymbolicZero

from brdffit.models.base import linear_model
from brdffit.models.he_series import (  # noqa: F401  (he.WAVELENGTHS, he.fresnel_cook, ...)
    _A_MAX,
    _COS_FLOOR,
    _EXP_DEAD,
    _LN2,
    _SQRT_8PI,
    _SQRT_PI,
    CHUNK,
    EPS,
    NEWTON_STEPS,
    ROUGH_THRESHOLD,
    TAYLOR_TERMS,
    WAVELENGTHS,
    _cot,
    _lam,
    _newton,
    _prefix_count,
    _s1_k,
    _series_chunk,
    _series_sums,
    fresnel_cook,
)
from brdffit.models.param import Param
from brdffit.models.registry import REGISTRY, register
from brdffit.models.space import FitSpace

# ----------------------------------------------------------------------------------------------------------
# Prepared geometry: every per-pair term that does not depend on (σ0, τ, η)

#: Absolute truncation bound of the series, per unit ks (1/sr): a pair's series is not summed where
#: G/(π cosθi cosθo) · N_c · e^{−E_c/64} < TRUNC in every channel (a bound on its F S G D_c/(π cosθi cosθo),
#: see `_series_bound`); its value is then 0 instead of a number below TRUNC. None: never truncate.
TRUNC = 1e-30


#: Pairs per block: `lobe_prepared` evaluates the geometry in blocks of this many pairs (`lax.map`), so that
#: the closed-form factors, the packing of the series pairs and the term loop work on cache-resident arrays
#: (whole-set arrays measured 2-3x slower on the 2-core CPU). Read by `prepare` (at trace time).
BLOCK = 16384


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["cot_i", "cot_o", "c", "gfac", "inv_cc", "log_geo", "vz2", "vxy2"],
    meta_fields=["size"],
)
@dataclasses.dataclass(frozen=True)
class PreparedPairs:
    """The parameter-free per-pair terms of the He lobe for fixed directions (`prepare`), a pytree.

    Arrays (n_blocks, block) (the flat pairs padded to whole blocks); `size` is the number of real pairs.
    Padding pairs and pairs below the horizon have inv_cc = 0 (and safe values elsewhere), so their lobe is
    exactly 0 and their series is never summed. G and 1/(π cosθi cosθo) are kept apart: their product
    overflows at grazing (cosθ → 1e−100), where S → 0 compensates; they are multiplied after S, as in Eq. 71."""

    cot_i: jax.Array  # cotθi = cosθ/sinθ (cosθ floored at 1e-100; _COT_INF at θ = 0)
    cot_o: jax.Array  # cotθo
    c: jax.Array  # wi·h = |v|/2 (Fresnel's cosine)
    gfac: jax.Array  # G = |v|⁴/v_z² (Eq. 76, closed form)
    inv_cc: jax.Array  # 1/(π cosθi cosθo) (Eq. 71); 0 below the horizon
    log_geo: jax.Array  # ≥ ln(G/(π cosθi cosθo)) (within ln 4; −inf below the horizon), for the truncation bound
    vz2: jax.Array  # v_z² = (cosθi + cosθo)²
    vxy2: jax.Array  # v_x² + v_y²
    size: int


def _pad_blocks(x, fill, block):
    """(n,) -> (n_blocks, block), padded with `fill`."""
    n = x.shape[0]
    n_blocks = max(1, -(-n // block))
    x = jnp.concatenate([x, jnp.full((n_blocks * block - n,), fill, x.dtype)])
    return x.reshape(n_blocks, block)


def prepare(wi, wo) -> PreparedPairs:
    """The `PreparedPairs` of direction pairs wi, wo (n, 3) (flat batches; float64): compute it once per
    measurement set, then evaluate the lobe at any params with `lobe_prepared`."""
    wi = jnp.asarray(wi, dtype=jnp.float64).reshape(-1, 3)
    wo = jnp.asarray(wo, dtype=jnp.float64).reshape(-1, 3)
    n = wi.shape[0]
    up = (wi[..., 2] > 0.0) & (wo[..., 2] > 0.0)
    zhat = jnp.array([0.0, 0.0, 1.0])
    # safe directions below the horizon (inv_cc = 0 there); cosθ floored (see the module docstring)
    wi = jnp.where(up[..., None], wi, zhat)
    wo = jnp.where(up[..., None], wo, zhat)
    ci, co = jnp.maximum(wi[..., 2], _COS_FLOOR), jnp.maximum(wo[..., 2], _COS_FLOOR)
    wi, wo = wi.at[..., 2].set(ci), wo.at[..., 2].set(co)
    v = wi + wo
    v2 = jnp.sum(v * v, axis=-1)
    vz2 = v[..., 2] ** 2
    gfac = (v2 / v[..., 2]) ** 2
    inv_cc = jnp.where(up, 1.0 / (jnp.pi * ci * co), 0.0)
    # an upper bound on ln(G/(π cosθi cosθo)) from the binary exponents (x = m 2^k, m < 1: ln x < k ln 2), which
    # is all the truncation bound needs and costs no logarithm
    log_geo = jnp.where(up, (jnp.frexp(gfac)[1] + jnp.frexp(inv_cc)[1]).astype(jnp.float64) * _LN2, -jnp.inf)
    block = n if BLOCK is None else min(BLOCK, max(n, 1))
    fields = [(_cot(ci), 1.0), (_cot(co), 1.0), (0.5 * jnp.sqrt(v2), 1.0), (gfac, 1.0), (inv_cc, 0.0)]
    fields += [(log_geo, -jnp.inf), (vz2, 4.0), (v[..., 0] ** 2 + v[..., 1] ** 2, 0.0)]
    return PreparedPairs(*(_pad_blocks(x, fill, block) for x, fill in fields), size=n)


# ----------------------------------------------------------------------------------------------------------
# The lobe from prepared geometry, with its partial derivatives


def _series_bound(geom, tau, e):
    """ln of an upper bound on F S G D_c/(π cosθi cosθo) from the series, per channel (3, n): with F, S ≤ 1 and
    e^{−E/m} ≤ e^{−E/64} for m ≤ 64, T = Σ_{m≤M} e^{−g−E/m} g^m/(m!·m) ≤ e^{−E/64} P(1 ≤ Poisson(g) ≤ 64)
    ≤ e^{−E/64}, and D = N T. The tangents obey like bounds (0 ≤ V ≤ T, 0 ≤ U ≤ e^{−E/64})."""
    ln_n = jnp.log(0.25 * (jnp.pi / _lam()[:, None]) ** 2 * (tau * tau))  # ln N_c, (3, 1) or (3, n)
    return geom.log_geo + ln_n - e * (1.0 / TAYLOR_TERMS)


def _lobe_terms(sigma0, tau, eta, geom: PreparedPairs, derivs: bool):
    """f_dd (n, 3) from prepared geometry and, with `derivs`, its partials (∂/∂σ0, ∂/∂τ, ∂/∂η), each (n, 3).

    σ0 and τ enter S1, K (hence x and the effective σ = σ0/√(1 + x²)) only through r = τ/(2σ0), so those
    derivatives are taken with respect to r once; D depends on σ and τ (Eqs. 78–79)."""
    lam = _lam()[:, None]
    sigma0 = jnp.asarray(sigma0, jnp.float64)
    tau = jnp.asarray(tau, jnp.float64)
    rough0 = sigma0 < EPS
    r = tau / (2.0 * jnp.where(rough0, 1.0, sigma0))
    s1i, ki, dsi, dki = _s1_k(r, geom.cot_i, derivs)
    s1o, ko, dso, dko = _s1_k(r, geom.cot_o, derivs)
    s = jnp.where(rough0, 1.0, s1i * s1o)
    f0 = (ki + ko) / _SQRT_8PI
    x, dx = _newton(f0, (dki + dko) / _SQRT_8PI if derivs else None)
    h = 1.0 / jnp.sqrt(1.0 + x * x)
    alive = sigma0 > EPS
    sigma = jnp.where(alive, sigma0 * h, 0.0)
    # D (Eqs. 78–79), channels first
    k_g = (2.0 * jnp.pi / lam) ** 2
    k_e = (jnp.pi / lam) ** 2
    g = k_g * (sigma * sigma * geom.vz2)
    e = k_e * (tau * tau * geom.vxy2)
    n_c = 0.25 * k_e * tau * tau
    ghat = g[0]  # = min_c g_c (λ_R is the longest)
    rough = ghat > ROUGH_THRESHOLD
    w = jnp.clip(ghat - ROUGH_THRESHOLD, 0.0, 1.0)
    # rough limit N_c e^{−E_c/g_c}/g_c = y/(4 v_z²) e^{−y v_xy²/v_z²}, y = τ²/(4σ²): the same in every channel
    y = jnp.where(rough, tau * tau / (4.0 * jnp.where(rough, sigma * sigma, 1.0)), 0.0)
    yt = y * geom.vxy2 / geom.vz2
    d_r = jnp.where(rough, y / (4.0 * geom.vz2) * jnp.exp(-yt), 0.0)
    smooth = ghat <= ROUGH_THRESHOLD + 1.0
    g_s, e_s = jnp.where(smooth, g, 0.0), jnp.where(smooth, e, 0.0)
    live = (geom.inv_cc > 0.0) & smooth & (ghat > 0.0) & jnp.any(-g_s - e_s * (1.0 / TAYLOR_TERMS) >= _EXP_DEAD, axis=0)
    if TRUNC is not None:
        live = live & jnp.any(_series_bound(geom, tau, e_s) >= math.log(TRUNC), axis=0)
    sums = _series_sums_if_any(g_s, e_s, live, derivs)
    t = sums[0]
    d = (1.0 - w) * (n_c * t) + w * d_r
    fres = fresnel_cook(eta, geom.c)
    amp = fres * s * geom.gfac * geom.inv_cc  # F S G/(π cosθi cosθo), in Eq. 71's order (see `PreparedPairs`)
    f = amp[:, None] * d.T
    if not derivs:
        return f, None
    u_s, v_s = sums[1], sums[2]
    # d/dr of S and of h = 1/√(1 + x²); then dσ/dσ0 = h − r dh/dr, dσ/dτ = ½ dh/dr (σ0 ∂r/∂τ = ½)
    ds_dr = jnp.where(rough0, 0.0, dsi * s1o + s1i * dso)
    dh_dr = -x * h * h * h * dx
    dsig = (jnp.where(alive, h - r * dh_dr, 0.0), jnp.where(alive, 0.5 * dh_dr, 0.0))
    ds = (ds_dr * (-r / jnp.where(rough0, 1.0, sigma0)), ds_dr * (r / tau))
    blend = (ghat > ROUGH_THRESHOLD) & (ghat < ROUGH_THRESHOLD + 1.0)
    parts = []
    for p, dtau in enumerate((0.0, 1.0)):
        dg = 2.0 * k_g * (sigma * geom.vz2 * dsig[p])  # (3, n)
        de = 2.0 * k_e * (tau * geom.vxy2 * dtau)
        dn = 0.5 * k_e * tau * dtau
        dt = (u_s - t) * dg - v_s * de
        dw = jnp.where(blend, dg[0], 0.0)
        # dD_R = D_R (1 − y v_xy²/v_z²) (2dτ/τ − 2dσ/σ)
        dd_r = d_r * (1.0 - yt) * 2.0 * (dtau / tau - dsig[p] / jnp.where(rough, sigma, 1.0))
        dd = (1.0 - w) * (dn * t + n_c * dt) + dw * (d_r - n_c * t) + w * dd_r
        parts.append((fres * ds[p] * geom.gfac * geom.inv_cc)[:, None] * d.T + amp[:, None] * dd.T)
    eta = jnp.asarray(eta, jnp.float64)
    dfres = jax.jvp(lambda q: fresnel_cook(q, geom.c), (eta,), (jnp.ones_like(eta),))[1]
    parts.append((dfres * s * geom.gfac * geom.inv_cc)[:, None] * d.T)
    return f, tuple(parts)


def _series_sums_if_any(g, e, live, tangent):
    """`_series_sums`, skipped (zeros) when no pair is live (the rough regime of most fits)."""
    zeros = lambda: (jnp.zeros_like(g),) * (3 if tangent else 1)
    return jax.lax.cond(jnp.any(live), lambda: _series_sums(g, e, live, tangent), zeros)


@jax.custom_jvp
def _lobe(sigma0, tau, eta, geom):
    return _lobe_terms(sigma0, tau, eta, geom, derivs=False)[0]


def _lobe_jvp(primals, tangents):
    sigma0, tau, eta, geom = primals
    dgeom = tangents[3]
    if not all(type(t) is SymbolicZero for t in jax.tree_util.tree_leaves(dgeom)):
        raise NotImplementedError("he.lobe_prepared: derivatives with respect to the prepared geometry")
    # the barrier materialises the partials once: fused into the tangent outputs (3 of them in a fitter step)
    # XLA would recompute them per output (measured 2x slower)
    f, (j_s, j_t, j_e) = jax.lax.optimization_barrier(_lobe_terms(sigma0, tau, eta, geom, derivs=True))
    out = jnp.zeros_like(f)
    for jac, dp in ((j_s, tangents[0]), (j_t, tangents[1]), (j_e, tangents[2])):
        if type(dp) is not SymbolicZero:
            out = out + jac * jnp.asarray(dp)[..., None]
    return f, out


_lobe.defjvp(_lobe_jvp, symbolic_zeros=True)


def lobe_prepared(shape, geom: PreparedPairs):
    """The lobe f_dd (n, 3) at shape params {"sigma", "tau", "eta"} (scalars, or (n,) per pair) from `prepare`.

    Equal to `lobe(shape, wi, wo)` (HE_MODEL.md §1–§7) up to rounding, except that values below `TRUNC` may be
    0. Differentiable in the shape params (forward mode by a custom rule with hand-written partials, reverse
    mode by transposition); the geometry is a constant (differentiating with respect to it raises)."""
    n_blocks, block = geom.inv_cc.shape
    params = [jnp.asarray(shape[k], jnp.float64) for k in ("sigma", "tau", "eta")]
    scalar = [x.ndim == 0 for x in params]
    per_pair = [
        _pad_blocks(jnp.broadcast_to(x, (geom.size,)), 1.0, block)
        for x, sc in zip(params, scalar, strict=True)
        if not sc
    ]

    def one(args):
        g, rest = args[0], iter(args[1:])
        p = [x if sc else next(rest) for x, sc in zip(params, scalar, strict=True)]
        return _lobe(*p, g)

    if n_blocks == 1:
        out = one((jax.tree_util.tree_map(lambda x: x[0], geom), *(x[0] for x in per_pair)))[None]
    else:
        out = jax.lax.map(one, (geom, *per_pair))
    return out.reshape(n_blocks * block, 3)[: geom.size]


def he_dd(sigma0, tau, eta, wi, wo):
    """Directional-diffuse He lobe f_dd,c(wi, wo) (per unit ks), shape (..., 3), 1/sr.

    f_dd = F(η, wi·h) S(σ0, τ) G D_c(σ, τ) / (π cosθi cosθo) (He'91 Eq. 71), 0 unless z(wi) > 0 and
    z(wo) > 0. sigma0, tau, eta are scalars, or arrays that broadcast against the batch shape of wi, wo.
    Inputs are cast to float64. The same as `lobe_prepared` on `prepare(wi, wo)`.

    A single pair goes through `_he_dd_pair`, whose batching rule evaluates a `jax.vmap` of it (the renderer
    shades one ray at a time under vmap, brdffit.render.scene) as one call on the whole batch, so that the series
    is packed to the pairs that need it across the batch, not run for every ray (the same values).
    """
    wi = jnp.asarray(wi, dtype=jnp.float64)
    wo = jnp.asarray(wo, dtype=jnp.float64)
    params = [jnp.asarray(x, dtype=jnp.float64) for x in (sigma0, tau, eta)]
    shape = jnp.broadcast_shapes(wi.shape[:-1], wo.shape[:-1], *(x.shape for x in params))
    if math.prod(shape) == 1:
        flat = [x.reshape(()) for x in params] + [x.reshape(3) for x in (wi, wo)]
        return _he_dd_pair(*flat).reshape(shape + (3,))
    return _he_dd_flat(*params, wi, wo, shape)


def _he_dd_flat(sigma0, tau, eta, wi, wo, shape):
    """`he_dd` on arrays broadcast to the batch shape `shape`."""
    size = math.prod(shape)
    flat = lambda x, tail: jnp.broadcast_to(x, shape + tail).reshape((size,) + tail)
    p = {k: x if x.ndim == 0 else flat(x, ()) for k, x in zip(("sigma", "tau", "eta"), (sigma0, tau, eta), strict=True)}
    return lobe_prepared(p, prepare(flat(wi, (3,)), flat(wo, (3,)))).reshape(shape + (3,))


@jax.custom_jvp
def _he_dd_pair(sigma0, tau, eta, wi, wo):
    """`he_dd` of one pair: scalars σ0, τ, η, directions (3,) → (3,). Its values come from `_he_dd_batched` (one
    call per vmapped batch); its derivatives in σ0, τ, η are those of `_he_dd_flat` (the fitter's rule)."""
    return _he_dd_batched(sigma0, tau, eta, wi, wo)


def _he_dd_pair_jvp(primals, tangents):
    params, (wi, wo) = primals[:3], primals[3:]
    if not all(type(t) is SymbolicZero for t in tangents[3:]):
        raise NotImplementedError("he.he_dd: derivatives with respect to the directions")
    tangents = [jnp.zeros_like(p) if type(t) is SymbolicZero else t for p, t in zip(params, tangents[:3], strict=True)]
    return jax.jvp(lambda *q: _he_dd_flat(*q, wi, wo, ()), tuple(params), tuple(tangents))


_he_dd_pair.defjvp(_he_dd_pair_jvp, symbolic_zeros=True)


@custom_vmap
def _he_dd_batched(sigma0, tau, eta, wi, wo):
    return _he_dd_flat(sigma0, tau, eta, wi, wo, ())


@_he_dd_batched.def_vmap
def _he_dd_batched_vmap(axis_size, in_batched, *args):
    # the batched arguments have the batch axis first; unbatched ones broadcast against them (scalar params stay
    # scalars: the lobe's fast path). The lobe of the axis_size pairs in one call.
    del axis_size, in_batched
    return he_dd(*args), True


def shadowing1(sigma0, tau, cos_t):
    """Single-direction shadowing S1(θ) of He'91 Eqs. 24–25 with the e^{−a²} erratum (`he_eq25::Errata`).

    a = τ cotθ/(2σ0), Λ(a) = e^{−a²}/(2√π a) − ½erfc(a), S1 = (1 − ½erfc(a))/(1 + Λ(a)); S1 = 1 for σ0 < ε
    and at θ = 0 (a = +∞). Evaluated as q/(q + e^{−a²}), q = 2√π a (1 − ½erfc a), which is the same
    quotient without the 1/a (finite and → 0 at grazing). Broadcasts over sigma0, tau, cos_t.
    """
    sigma0 = jnp.asarray(sigma0, dtype=jnp.float64)
    r = tau / (2.0 * jnp.where(sigma0 < EPS, 1.0, sigma0))
    return jnp.where(sigma0 < EPS, 1.0, _s1_k(r, _cot(jnp.asarray(cos_t, jnp.float64)), False)[0])


def effective_sigma(sigma0, tau, cos_i, cos_o):
    """Effective rms roughness σ of He'91 Eqs. 80–83 (µm).

    f0 = (K(θi) + K(θo))/√(8π), K(θ) = tanθ erfc(τ/(2σ0 tanθ)); x solves x e^{x²/2} = f0 by exactly 4 Newton
    steps x ← x − (x e^{x²/2} − f0)/((1 + x²) e^{x²/2}) (written as x − (x − f0 e^{−x²/2})/(1 + x²), which cannot
    overflow; the derivative (1 + x²) e^{x²/2} ≥ 1 > ε, so no step is ever skipped) from x0 = f0 if f0 ≤ 1
    else √(2 ln f0); σ = σ0/√(1 + x²), and σ = 0 for σ0 ≤ ε.
    """
    sigma0 = jnp.asarray(sigma0, dtype=jnp.float64)
    r = tau / (2.0 * jnp.where(sigma0 <= EPS, 1.0, sigma0))
    k = sum(_s1_k(r, _cot(jnp.asarray(c, jnp.float64)), False)[1] for c in (cos_i, cos_o))
    x = _newton(k / _SQRT_8PI, None)[0]
    return jnp.where(sigma0 > EPS, sigma0 / jnp.sqrt(1.0 + x * x), 0.0)


def geometric_factor(wi, wo):
    """G of He'91 Eq. 76 in closed form: (|v|²/v_z)² = 2(1 + wi·wo)/cos²θh, v = wi + wo.

    BBM's frame-based form is NaN at θ = 0 and is replaced by 1 in the retro cone; this is the exact value
    there too (4/cos²θ at wi = wo). Requires v_z > 0.
    """
    v = wi + wo
    v2 = jnp.sum(v * v, axis=-1)
    return (v2 / v[..., 2]) ** 2


def regime(sigma0, tau, wi, wo):
    """ĝ = min_c g_c (= g_R) at (wi, wo): ≤ 18 pure series, > 19 pure rough approximation, blend between."""
    ci = jnp.maximum(wi[..., 2], _COS_FLOOR)
    co = jnp.maximum(wo[..., 2], _COS_FLOOR)
    sigma = effective_sigma(sigma0, tau, ci, co)
    return (2.0 * jnp.pi * sigma * (ci + co) / max(WAVELENGTHS)) ** 2


def lobe(params, wi, wo):
    """`lobe_fn` of the registered model: he_dd(params["sigma"], params["tau"], params["eta"], wi, wo)."""
    return he_dd(params["sigma"], params["tau"], params["eta"], wi, wo)


SHAPE_PARAMS = (
    Param("sigma", 0.001, 20.0, 0.18, doc="rms surface height σ0, µm (He'91 σ0)"),
    Param("tau", 0.5, 300.0, 3.0, doc="autocorrelation length τ, µm"),
    Param("eta", 1.0, 30.0, 1.3, doc="real index of refraction η (Cook Fresnel)"),
)

SUMMARY = (
    "He-Torrance-Sillion-Greenberg 1991 directional-diffuse term (Beckmann series / rough limit, "
    "He shadowing, Cook Fresnel, real eta), no specular spike, as in Ngan et al. 2005 (BBM NganHe)"
)

#: He's start strategy. In the series regime (ĝ ≤ 18) its lobe is a narrow diffraction peak whose position and
#: width move with all three params, and the cost has many local minima. On the recovery targets
#: (tests/test_fit.py) a 6³ grid with 3 LM runs finds the global minimum for 4 of 5, a 9³ grid with 8 LM runs
#: (from the grid's local minima first) for all 5; the other models need neither. The 729 points are scored on
#: every 8th bin of the coarse set (its lobe costs ~30× a GGX lobe per bin); the LM runs use the whole coarse set.
#: In the rough regime the lobe depends on σ/τ only (HE_MODEL.md §7), so recovery is tested in the series regime
#: (ĝ ≤ 18 at normal incidence), where σ, τ and η are all identifiable.
SPACE = FitSpace(
    SHAPE_PARAMS,
    grid_points=200,
    n_starts=8,
    grid_bins=8,
    identifiable=(("sigma", 0.03, 0.12), ("tau", 8.0, 40.0), ("eta", 1.2, 3.0)),
)

#: He's lobe costs about 5 closed-form lobes per bin (`Model.eval_cost`): measured on the standard set (909,696 bins,
#: the series regime, 2-core AMD EPYC, 2026-12-25; `benchmarks/step_cost.py`, benchmarks/RESULTS.md) one pass of
#: the fitter's moments took 5.1-6.0x GGX's for the value and 4.9x GGX's with 2 for its 3 tangents, the prepared lobe
#: (`lobe_prepared`) with its hand-written partials. Its `brdffit.fit.space.step_work` is then 20, below
#: `brdffit.report.build.EXPENSIVE_WORK`, so the report polishes He on the standard set like every closed-form
#: model, with no subset of its own (issue 18); the 20 this was before dated from the lobe before `prepare`.
EVAL_COST = 5.0

if "he" in REGISTRY:  # re-import (e.g. importlib.reload): keep the first registration
    MODEL = REGISTRY["he"]
else:
    MODEL = register(
        linear_model(
            "he", SHAPE_PARAMS, lobe, SUMMARY, reciprocal=True, energy_conserving=False, rgb_lobe=True, space=SPACE,
            fitted=True,
            eval_cost=EVAL_COST,
        )
    )
