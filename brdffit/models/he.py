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

Numerics: float64; batched over (..., 3) directions, no Python loops over samples. Batches above `BLOCK`
pairs run in `lax.map` blocks. In each block the series is summed only for the pairs that use it (ĝ ≤ 19,
above the horizon, not every term underflowing): they are packed, in order, into chunks of `CHUNK` pairs,
and each chunk runs a `lax.while_loop` over m that exits once every pair in it has met BBM's stop rule (at
most 64 terms). The terms are formed with the same operations as in a fixed 64-term loop, so the values are
those of that loop; pairs in the rough regime (ĝ > 19: most pairs of most fits) do no series work at all.
Forward mode through the series is a custom JVP, dT = (Σ_m (m/g) t_m − T) dg − Σ_m (t_m/m) dE, summed in
the same loop; it is linear in the tangents, so reverse mode works too. Forward- and reverse-mode derivatives
with respect to sigma, tau, eta are finite everywhere above the horizon: every branch that would be inf/NaN
where it is not selected (cot θ = ∞ at θ = 0, erfc of large arguments, g^m/m! overflow when ĝ > 19, 1/g
when ĝ ≤ 18, √ln f0 at f0 ≤ 1) is fed safe inputs ("double where"). Cosines are floored at 1e−100 inside
the formulas (f_dd is continuous as z → 0⁺, so only directions with 0 < z < 1e−100 see the floor); f_dd is
exactly 0 when z(wi) ≤ 0 or z(wo) ≤ 0.
XLA on CPU flushes subnormals to zero; this changes the adaptive stop (hence values) only where every
channel's series terms are subnormal, i.e. for lobe values below about 1e−250.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from jax.scipy.special import erfc

from brdffit.models.base import linear_model
from brdffit.models.param import Param
from brdffit.models.registry import REGISTRY, register
from brdffit.models.space import FitSpace

#: Wavelengths of the R, G, B channels in µm (BBM `Config::wavelength()`).
WAVELENGTHS = (0.645, 0.526, 0.444)
#: Machine epsilon of float64, the ε of HE_MODEL.md (BBM `Constants::Epsilon` for doubleRGB).
EPS = 2.220446049250313e-16
#: Number of Taylor terms of the series (Eq. 78), the template argument 64.
TAYLOR_TERMS = 64
#: Newton–Raphson steps for the effective roughness (Eq. 81), the template argument 4.
NEWTON_STEPS = 4
#: ĝ above which the rough approximation is blended in (over [18, 19]).
ROUGH_THRESHOLD = 18.0

# a = τ cotθ/(2σ0) at and above which erfc(a) == 0 and exp(−a²) == 0 in float64, so S1 = 1 and K = 0 exactly.
_A_MAX = 30.0
# Floor on cosθ inside the formulas (keeps cosθi cosθo, v_z² and |v|⁴ from underflowing).
_COS_FLOOR = 1e-100
_SQRT_PI = math.sqrt(math.pi)
_SQRT_8PI = math.sqrt(8.0 * math.pi)


def _lam():
    return jnp.asarray(WAVELENGTHS, dtype=jnp.float64)


def _arg_a(sigma0, tau, cos_t):
    """a = τ cotθ/(2σ0) where it is below _A_MAX (mask `ok`), else _A_MAX; also returns tanθ (safe)."""
    sin_t = jnp.sqrt(jnp.maximum(0.0, 1.0 - cos_t * cos_t))
    ok = 2.0 * sigma0 * sin_t * _A_MAX > tau * cos_t  # a < _A_MAX (false at θ = 0, where cot θ = +inf)
    den = jnp.where(ok, 2.0 * sigma0 * sin_t, 1.0)
    a = jnp.where(ok, tau * cos_t / den, _A_MAX)
    tan_t = jnp.where(ok, sin_t, 0.0) / cos_t
    return a, ok, tan_t


def shadowing1(sigma0, tau, cos_t):
    """Single-direction shadowing S1(θ) of He'91 Eqs. 24–25 with the e^{−a²} erratum (`he_eq25::Errata`).

    a = τ cotθ/(2σ0), Λ(a) = e^{−a²}/(2√π a) − ½erfc(a), S1 = (1 − ½erfc(a))/(1 + Λ(a)); S1 = 1 for σ0 < ε
    and at θ = 0 (a = +∞). Evaluated as q/(q + e^{−a²}), q = 2√π a (1 − ½erfc a), which is the same
    quotient without the 1/a (finite and → 0 at grazing). Broadcasts over sigma0, tau, cos_t.
    """
    sigma0 = jnp.asarray(sigma0, dtype=jnp.float64)
    a, ok, _ = _arg_a(sigma0, tau, cos_t)
    q = 2.0 * _SQRT_PI * a * (1.0 - 0.5 * erfc(a))
    s1 = q / (q + jnp.exp(-a * a))
    return jnp.where(ok & (sigma0 >= EPS), s1, 1.0)


def shadowing(sigma0, tau, cos_i, cos_o):
    """S = S1(θi) S1(θo) (He'91 Eq. 24), with σ0 (not the effective σ)."""
    return shadowing1(sigma0, tau, cos_i) * shadowing1(sigma0, tau, cos_o)


def _k_term(sigma0, tau, cos_t):
    """K(θ) = tanθ erfc(τ/(2σ0 tanθ)) (Eqs. 82–83), 0 where tanθ ≤ ε (there erfc(a) = 0 anyway)."""
    a, ok, tan_t = _arg_a(sigma0, tau, cos_t)
    return jnp.where(ok, tan_t * erfc(a), 0.0)


def effective_sigma(sigma0, tau, cos_i, cos_o):
    """Effective rms roughness σ of He'91 Eqs. 80–83 (µm).

    f0 = (K(θi) + K(θo))/√(8π); x solves x e^{x²/2} = f0 by exactly 4 Newton steps
    x ← x − (x e^{x²/2} − f0)/((1 + x²) e^{x²/2}) (written as x − (x − f0 e^{−x²/2})/(1 + x²), which cannot
    overflow; the derivative (1 + x²) e^{x²/2} ≥ 1 > ε, so no step is ever skipped) from x0 = f0 if f0 ≤ 1
    else √(2 ln f0); σ = σ0/√(1 + x²), and σ = 0 for σ0 ≤ ε.
    """
    sigma0 = jnp.asarray(sigma0, dtype=jnp.float64)
    f0 = (_k_term(sigma0, tau, cos_i) + _k_term(sigma0, tau, cos_o)) / _SQRT_8PI
    big = f0 > 1.0
    x = jnp.where(big, jnp.sqrt(2.0 * jnp.log(jnp.where(big, f0, 2.0))), f0)
    # 4 fixed steps, vectorised over samples. As a loop (the same arithmetic as unrolled), so that XLA keeps one
    # kernel per step for the forward-mode derivative as well: unrolled, it splits that into ~50 memory-bound
    # kernels (3x slower JVP of the whole lobe).
    x = jax.lax.fori_loop(0, NEWTON_STEPS, lambda _, x: x - (x - f0 * jnp.exp(-0.5 * x * x)) / (1.0 + x * x), x)
    return jnp.where(sigma0 > EPS, sigma0 / jnp.sqrt(1.0 + x * x), 0.0)


def geometric_factor(wi, wo):
    """G of He'91 Eq. 76 in closed form: (|v|²/v_z)² = 2(1 + wi·wo)/cos²θh, v = wi + wo.

    BBM's frame-based form is NaN at θ = 0 and is replaced by 1 in the retro cone; this is the exact value
    there too (4/cos²θ at wi = wo). Requires v_z > 0.
    """
    v = wi + wo
    v2 = jnp.sum(v * v, axis=-1)
    return (v2 / v[..., 2]) ** 2


def fresnel_cook(eta, c):
    """Cook & Torrance 1982 unpolarised dielectric Fresnel reflectance (BBM `fresnel::cook`), real η.

    g = √max(0, η² − 1 + c²), F = max(0, ½ ((g − c)/(g + c))² [1 + ((c(g + c) − 1)/(c(g − c) + 1))²]).
    g − c is formed as (η² − 1)/(g + c), so F = 0 exactly at η = 1 and η ≈ 1 loses no digits.
    """
    eta = jnp.asarray(eta, dtype=jnp.float64)
    e2m1 = (eta - 1.0) * (eta + 1.0)
    g = jnp.sqrt(jnp.maximum(0.0, e2m1 + c * c))
    gpc = g + c
    gmc = e2m1 / gpc
    r1 = gmc / gpc
    r2 = (c * gpc - 1.0) / (c * gmc + 1.0)
    return jnp.maximum(0.0, 0.5 * r1 * r1 * (1.0 + r2 * r2))


#: Pairs per chunk of the series loop (Eq. 78). In each block (`BLOCK`) only the pairs that need the series
#: (ĝ ≤ 19, some term non-zero) are packed, in order, into chunks of this many; each chunk runs its term loop
#: only until every pair in it has met BBM's stop rule. None: one chunk per block. Read at trace time.
CHUNK = 512

# −g − E/64 below this in every channel: exp underflows, every term is exactly 0 (so T = 0 and no stop ever
# fires; such pairs are left out of the loop instead of running all 64 terms).
_EXP_DEAD = -800.0


def _series_chunk(g, e, alive, tangent):
    """The term loop on one chunk: channels first, g, e (3, n), alive (n,) (pairs still summing).

    A `while_loop` over m = 1..64 that exits once no pair of the chunk is summing. The carry holds g^m/m!
    (built as ∏ g/m) and T; term m is added while the mask holds, then the mask drops where
    min_c t_m < ε and min_c t_m < min_c t_{m−1} (t_0 = 0): the term that triggers the stop is included, as in
    BBM. The terms are formed exactly as before the loop was made adaptive (same operations, same order).
    With `tangent` it also sums U = Σ_m g^{m−1}/m! e^{−g−E/m} = Σ_m (m/g) t_m and V = Σ_m t_m/m, so that
    dT = (U − T) dg − V dE (the summed terms are fixed by the stop rule, which is piecewise constant).
    Returns a tuple of (3, n) arrays: (T,) or (T, U, V).
    """
    sums = (jnp.zeros_like(g),) * (3 if tangent else 1)
    init = (jnp.asarray(0, jnp.int32), jnp.ones_like(g), sums, jnp.zeros_like(g[0]), alive)

    def cond(carry):
        k, _, _, _, alive = carry
        return (k < TAYLOR_TERMS) & jnp.any(alive)

    def body(carry):
        k, prod, sums, prev, alive = carry
        inv_m = 1.0 / (k + 1).astype(g.dtype)  # one scalar division per step; multiplies per element
        ex = jnp.exp(-g - e * inv_m)
        new = prod * (g * inv_m)  # g^m/m!
        t = ex * new * inv_m
        on = alive[None]
        out = [sums[0] + jnp.where(on, t, 0.0)]
        if tangent:
            out.append(sums[1] + jnp.where(on, ex * prod * inv_m, 0.0))  # (m/g) t_m, also at g = 0
            out.append(sums[2] + jnp.where(on, t * inv_m, 0.0))
        tmin = jnp.minimum(jnp.minimum(t[0], t[1]), t[2])
        alive = alive & ~((tmin < EPS) & (tmin < prev))
        return k + 1, new, tuple(out), tmin, alive

    return jax.lax.while_loop(cond, body, init)[2]


def _prefix_count(mask):
    """Inclusive running count of a 1-D bool mask (int32); a tree scan (much cheaper than cumsum on CPU)."""
    return jax.lax.associative_scan(jnp.add, mask.astype(jnp.int32))


def _series_sums(g, e, live, tangent):
    """T (and U, V) of `_series_chunk` for g, e (3, n), with the series summed only for `live` pairs (n,).

    The live pairs are packed, in order, to the front of (3, n_pad) arrays (a running count gives each its
    slot; 1-D gathers); a `while_loop` runs the term loop on ceil(count/CHUNK) chunks of the packed arrays
    (the rest are padding and never run); the sums are gathered back. Pairs that are not live get 0.
    """
    n = live.shape[0]
    if n == 0:
        return (jnp.zeros_like(g),) * (3 if tangent else 1)
    chunk = n if CHUNK is None else max(1, min(CHUNK, n))
    n_chunks_max = -(-n // chunk)
    n_pad = n_chunks_max * chunk
    pos = _prefix_count(live) - 1  # packed slot of each live pair
    count = pos[-1] + 1
    dest = jnp.where(live, pos, n_pad)  # out of range: dropped
    src = jnp.zeros((n_pad,), jnp.int32).at[dest].set(jnp.arange(n, dtype=jnp.int32), mode="drop")
    pack = lambda x: jnp.stack([x[c][src] for c in range(3)])  # 1-D gathers (a 2-D column gather is slow)
    gp, ep = pack(g), pack(e)
    alive = jnp.arange(n_pad, dtype=jnp.int32) < count
    n_out = 3 if tangent else 1
    outs0 = tuple(jnp.zeros((3, n_pad), g.dtype) for _ in range(n_out))

    def body(carry):
        j, outs = carry
        at = j * chunk
        cut = lambda x: jax.lax.dynamic_slice_in_dim(x, at, chunk, axis=-1)
        res = _series_chunk(cut(gp), cut(ep), cut(alive), tangent)
        outs = tuple(jax.lax.dynamic_update_slice_in_dim(o, r, at, axis=-1) for o, r in zip(outs, res, strict=True))
        return j + 1, outs

    n_chunks = (count + (chunk - 1)) // chunk
    outs = jax.lax.while_loop(lambda c: c[0] < n_chunks, body, (jnp.asarray(0, jnp.int32), outs0))[1]
    at = jnp.maximum(pos, 0)
    unpack = lambda x: jnp.where(live, jnp.stack([x[c][at] for c in range(3)]), 0.0)
    return tuple(unpack(o) for o in outs)


@jax.custom_jvp
def _series(g, e, live):
    """T_c = Σ_m e^{−g − E/m} g^m/(m!·m) with BBM's adaptive stop, for g, e (3, n) (channels first); 0 where
    `live` (n,) is false (callers pass live = False exactly where every term is 0 or the series is not used).

    Forward mode through a custom rule: dT = (U − T) dg − V dE with U, V summed in the same loop (see
    `_series_chunk`), which is cheap, and linear in the tangents (so reverse mode works too).
    """
    return _series_sums(g, e, live, tangent=False)[0]


@_series.defjvp
def _series_jvp(primals, tangents):
    g, e, live = primals
    dg, de, _ = tangents
    t, u, v = _series_sums(g, e, live, tangent=True)
    return t, (u - t) * dg - v * de


def _distribution_flat(sigma, tau, vxy2, vz, used=True):
    """D_c, channels first (3, n), for flat (n,) vxy2, vz and σ (effective), τ scalars or (n,).

    `used` (n,) False marks pairs whose value is discarded by the caller (below the horizon, padding): their
    series is not summed (D is then not the series value there).
    """
    lam = _lam()[:, None]
    k_tau = (jnp.pi * jnp.asarray(tau, dtype=jnp.float64) / lam) ** 2  # (πτ/λ)²
    g = (2.0 * jnp.pi * jnp.asarray(sigma, dtype=jnp.float64) * vz / lam) ** 2  # Eq. 79
    e = k_tau * vxy2
    g, e = jnp.broadcast_arrays(g, e)
    n = 0.25 * k_tau
    ghat = jnp.minimum(jnp.minimum(g[0], g[1]), g[2])
    rough = ghat > ROUGH_THRESHOLD
    w = jnp.clip(ghat - ROUGH_THRESHOLD, 0.0, 1.0)
    g_r = jnp.where(rough, g, 1.0)
    r = jnp.where(rough, jnp.exp(-e / g_r) / g_r, 0.0)
    smooth = ghat <= ROUGH_THRESHOLD + 1.0
    # the series only where it is used and some term can be non-zero (g = 0 or an underflowing exponent in
    # every channel give T = 0 exactly, as the full loop does)
    live = used & smooth & (ghat > 0.0) & jnp.any(-g - e * (1.0 / TAYLOR_TERMS) >= _EXP_DEAD, axis=0)
    t = _series(jnp.where(smooth, g, 0.0), jnp.where(smooth, e, 0.0), live)
    return n * ((1.0 - w) * t + w * r)


def distribution(sigma, tau, wi, wo):
    """D_c of He'91 Eqs. 78–79 (Westin's exponent), per channel, shape (..., 3); σ is the effective σ.

    Series for ĝ ≤ 19, rough approximation for ĝ > 18, blended linearly in ĝ over [18, 19]; see the module
    docstring. D = 0 when σ = 0. Requires v_z = cosθi + cosθo > 0.
    """
    v = jnp.asarray(wi, dtype=jnp.float64) + jnp.asarray(wo, dtype=jnp.float64)
    shape = jnp.broadcast_shapes(v.shape[:-1], jnp.shape(sigma), jnp.shape(tau))
    size = math.prod(shape)
    flat = lambda x: jnp.broadcast_to(x, shape).reshape(size)
    vxy2 = flat(v[..., 0] ** 2 + v[..., 1] ** 2)
    vz = flat(v[..., 2])
    sigma, tau = (x if jnp.ndim(x) == 0 else flat(x) for x in (sigma, tau))
    return _distribution_flat(sigma, tau, vxy2, vz).T.reshape(shape + (3,))


def _he_dd(sigma0, tau, eta, wi, wo):
    """he_dd on flat batches: wi, wo (n, 3), params scalars or (n,)."""
    up = (wi[..., 2] > 0.0) & (wo[..., 2] > 0.0)
    zhat = jnp.array([0.0, 0.0, 1.0])
    # safe directions below the horizon (result replaced by 0 there); cosθ floored (see module docstring)
    wi = jnp.where(up[..., None], wi, zhat)
    wo = jnp.where(up[..., None], wo, zhat)
    wi = wi.at[..., 2].set(jnp.maximum(wi[..., 2], _COS_FLOOR))
    wo = wo.at[..., 2].set(jnp.maximum(wo[..., 2], _COS_FLOOR))
    ci, co = wi[..., 2], wo[..., 2]
    v = wi + wo
    c = 0.5 * jnp.sqrt(jnp.sum(v * v, axis=-1))  # wi·h = √((1 + wi·wo)/2)
    sigma = effective_sigma(sigma0, tau, ci, co)
    f = fresnel_cook(eta, c) * shadowing(sigma0, tau, ci, co) * geometric_factor(wi, wo) / (jnp.pi * ci * co)
    d = _distribution_flat(sigma, tau, v[..., 0] ** 2 + v[..., 1] ** 2, v[..., 2], used=up)
    return jnp.where(up[:, None], f[:, None] * d.T, 0.0)


#: Batches larger than this are evaluated in blocks of this many pairs (`lax.map`), so that everything
#: (the closed-form factors, packing the series pairs, the term loop) works on cache-resident arrays.
#: None disables blocking (read at trace time).
BLOCK = 16384


def he_dd(sigma0, tau, eta, wi, wo):
    """Directional-diffuse He lobe f_dd,c(wi, wo) (per unit ks), shape (..., 3), 1/sr.

    f_dd = F(η, wi·h) S(σ0, τ) G D_c(σ, τ) / (π cosθi cosθo) (He'91 Eq. 71), 0 unless z(wi) > 0 and
    z(wo) > 0. sigma0, tau, eta are scalars, or arrays that broadcast against the batch shape of wi, wo.
    Inputs are cast to float64.
    """
    wi = jnp.asarray(wi, dtype=jnp.float64)
    wo = jnp.asarray(wo, dtype=jnp.float64)
    shape = jnp.broadcast_shapes(wi.shape[:-1], wo.shape[:-1])
    params = [jnp.asarray(x, dtype=jnp.float64) for x in (sigma0, tau, eta)]
    shape = jnp.broadcast_shapes(shape, *(x.shape for x in params))
    size = math.prod(shape)
    scalar = [x.ndim == 0 for x in params]  # scalar params are closed over, per-pair ones are blocked
    if BLOCK is None or size <= BLOCK:
        flat = lambda x, tail: jnp.broadcast_to(x, shape + tail).reshape((size,) + tail)
        p = [x if sc else flat(x, ()) for x, sc in zip(params, scalar, strict=True)]
        return _he_dd(*p, flat(wi, (3,)), flat(wo, (3,))).reshape(shape + (3,))
    n_blocks = -(-size // BLOCK)
    pad = n_blocks * BLOCK - size

    def blocks(x, tail, fill=None):  # (shape + tail) -> (n_blocks, BLOCK) + tail, padded with `fill` (or x[0])
        x = jnp.broadcast_to(x, shape + tail).reshape((size,) + tail)
        fill = jnp.broadcast_to(x[0] if fill is None else fill, (pad,) + tail)
        return jnp.concatenate([x, fill]).reshape((n_blocks, BLOCK) + tail)

    below = jnp.array([0.0, 0.0, -1.0])  # padding below the horizon: 0, and no series work
    per_pair = [blocks(x, ()) for x, sc in zip(params, scalar, strict=True) if not sc]

    def one(args):
        it = iter(args[2:])
        p = [x if sc else next(it) for x, sc in zip(params, scalar, strict=True)]
        return _he_dd(*p, args[0], args[1])

    out = jax.lax.map(one, (blocks(wi, (3,), below), blocks(wo, (3,), below), *per_pair))
    return out.reshape((n_blocks * BLOCK, 3))[:size].reshape(shape + (3,))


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

if "he" in REGISTRY:  # re-import (e.g. importlib.reload): keep the first registration
    MODEL = REGISTRY["he"]
else:
    MODEL = register(
        linear_model(
            "he", SHAPE_PARAMS, lobe, SUMMARY, reciprocal=True, energy_conserving=False, rgb_lobe=True, space=SPACE,
            fitted=True,
        )
    )
