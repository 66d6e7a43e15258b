"""He et al. 1991's machinery, as the published Ngan fits evaluate it (HE_MODEL.md; see `brdffit.models.he`
for the model): the RGB wavelengths, Cook's Fresnel of a real index, the per-direction shadowing S1 and K
(Eqs. 24–25, 82) and the Newton steps of the effective roughness (Eq. 81), and the adaptive Taylor series
Σ g^m e^{−g}/(m·m!) · exp(−E/m) summed in chunks of terms with BBM's stop rule.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from jax.scipy.special import erfc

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
_LN2 = math.log(2.0)
#: cotθ at θ = 0 (cot = +∞): a = τ cotθ/(2σ0) ≥ _A_MAX there for every τ/(2σ0) ≥ 3e-29.
_COT_INF = 1e30


def _lam():
    return jnp.asarray(WAVELENGTHS, dtype=jnp.float64)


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


def _cot(cos_t):
    sin_t = jnp.sqrt(jnp.maximum(0.0, 1.0 - cos_t * cos_t))
    return jnp.where(sin_t > 0.0, cos_t / jnp.where(sin_t > 0.0, sin_t, 1.0), _COT_INF)


def _s1_k(r, cot, derivs):
    """S1 (Eq. 25, erratum) and K (Eq. 82) of one direction at a = r cotθ, r = τ/(2σ0); with `derivs` also
    dS1/dr and dK/dr. S1 = q/(q + e^{−a²}), q = 2√π a (1 − ½erfc a); K = erfc(a)/cotθ; a ≥ _A_MAX: S1 = 1, K = 0."""
    a = r * cot
    ok = a < _A_MAX
    a = jnp.where(ok, a, _A_MAX)
    ec = erfc(a)
    ex = jnp.exp(-a * a)
    q = 2.0 * _SQRT_PI * a * (1.0 - 0.5 * ec)
    den = q + ex
    s1 = jnp.where(ok, q / den, 1.0)
    k = jnp.where(ok, ec / cot, 0.0)
    if not derivs:
        return s1, k, None, None
    dq = 2.0 * _SQRT_PI * (1.0 - 0.5 * ec) + 2.0 * a * ex  # dq/da (d erfc/da = −2e^{−a²}/√π)
    ds1 = jnp.where(ok, cot * ex * (dq + 2.0 * a * q) / (den * den), 0.0)  # dS1/da = e^{−a²}(q' + 2aq)/(q + e^{−a²})²
    dk = jnp.where(ok, (-2.0 / _SQRT_PI) * ex, 0.0)  # tanθ · d erfc(a)/dr, tanθ cotθ = 1
    return s1, k, ds1, dk


def _newton(f0, df0):
    """x with x e^{x²/2} = f0 by exactly 4 Newton steps from x0 = f0 (f0 ≤ 1) or √(2 ln f0) (Eq. 81, written
    as x − (x − f0 e^{−x²/2})/(1 + x²)); with a tangent df0 also dx (forward mode, by hand; else None)."""
    big = f0 > 1.0
    x = jnp.where(big, jnp.sqrt(2.0 * jnp.log(jnp.where(big, f0, 2.0))), f0)
    dx = None if df0 is None else jnp.where(big, df0 / (jnp.where(big, f0, 1.0) * jnp.where(big, x, 1.0)), df0)
    for _ in range(NEWTON_STEPS):
        w = jnp.exp(-0.5 * x * x)
        den = 1.0 + x * x
        num = x - f0 * w
        if dx is not None:
            dnum = dx * (1.0 + f0 * x * w) - w * df0
            dx = dx - (dnum * den - num * 2.0 * x * dx) / (den * den)
        x = x - num / den
    return x, dx
