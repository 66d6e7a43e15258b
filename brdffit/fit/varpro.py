"""Variable projection of a `kd/π + Σ ks_l·lobe_l` model, computed from fused weighted moments.

The Ngan objective (docs/metric.md) of a linear-in-albedo model is E² = Σ_b q_b Σ_c (f_p,c(b) − f_c(b))² with
q_b = w_b cos²θi_b / (3W). For fixed shape params u the albedos x_c (per channel c, K = L + 1 of them: kd
and one scale per lobe; K = L for a model without the diffuse term) are the non-negative least-squares
solution, and only u is iterated on: variable
projection (Golub & Pereyra 1973, "The differentiation of pseudo-inverses and nonlinear least squares
problems whose variables separate", SIAM J. Numer. Anal. 10(2); review: Golub & Pereyra 2003, Inverse
Problems 19, R1). Everything the Levenberg–Marquardt solver needs from the projected residual
r(u) = s ⊙ (Φ(u) x(u) − d), s = √q / RMS(d), is a quadratic form in a small matrix of weighted moments.

Moments. Per bin and channel the column vector

    F = [φ_0 = 1/π, φ_1 … φ_L (the lobes), ∂φ_l/∂u_i (l = 1…L, i = 1…p), d]            (m = K + L·p + 1)

and per channel the moment matrix M_c = Σ_b s_b² F_bc F_bcᵀ (m × m). Then with E_b selecting the basis
entries, E_i the ∂/∂u_i entries (E_i φ_k = ∂φ_k/∂u_i; φ_0 is constant) and e_d the data entry:

* normal equations G = E_bᵀ M E_b, h = E_bᵀ M e_d; x = NNLS(G, h) (`nnls_small`, exact);
* the derivative of the projection on its support, x'_i = G_SS⁻¹ (∂_i h − ∂_i G x)_S (Golub & Pereyra 1973,
  Eq. 4.1 restricted to the free albedos), with ∂_i G = E_iᵀ M E_b + E_bᵀ M E_i and ∂_i h = E_iᵀ M e_d,
  obtained as the JVP of `nnls_small`;
* the residual r = ρ·F with ρ = E_b x − e_d, and its full Golub–Pereyra Jacobian column
  ∂r/∂u_i = α_i·F with α_i = E_i x + E_b x'_i (both bin-wise linear in F), so that

      ‖r‖² = Σ_c ρ_cᵀ M_c ρ_c,   (JᵀJ)_ij = Σ_c α_ciᵀ M_c α_cj,   (Jᵀr)_i = Σ_c α_ciᵀ M_c ρ_c.

These are exactly the quantities the explicit 3N-long residual and its Jacobian give, at the cost of one pass
over the bins per LM step (the lobe, its p forward-mode tangents and the m(m+1)/2 weighted products per bin,
fused by XLA into its reductions), instead of materialising and re-reading 3N-long residual and Jacobian
columns.

Compressed residual. For the solver (optimistix) the pass is wrapped as a (p + 1)-vector residual with the
same Gauss–Newton model: with JᵀJ = RᵀR (R = Λ^½Vᵀ from the eigendecomposition),
r̃ = [R⁻ᵀ Jᵀr; √(‖r‖² − ‖R⁻ᵀJᵀr‖²)] and Jacobian J̃ = [R; 0], one has J̃ᵀJ̃ = JᵀJ, J̃ᵀr̃ = Jᵀr and
‖r̃‖² = ‖r‖², so ‖J̃δ + r̃‖² = ‖Jδ + r‖² for every step δ: every LM step, trust-region ratio and stopping test
is the one the full residual gives (the "QR compression" of a linear least-squares problem; e.g. Björck 1996,
"Numerical Methods for Least Squares Problems", §2.4). It is only valid for first-order use of the residual,
which is all a Gauss–Newton / LM method makes.

Rounding: ‖r‖² is formed as dd − 2xᵀh + xᵀGx from O(‖d‖²) moments, so it is exact to about 1e−15 of the
data's energy (the residuals are relative, ‖d‖² = 1); the fitter's stopping rule accounts for that floor,
and the error every result reports is recomputed bin by bin from the final params (`metrics.ngan_error`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from brdffit import metrics
from brdffit.measure import MeasurementSet
from brdffit.models import LinearModel

#: Relative cost below which ‖r‖² from moments is rounding noise (about 100 ulp of the data's energy, 1).
COST_FLOOR = 1e-14


class Target(NamedTuple):
    """A material's data on a measurement set with its residual weights (a pytree).

    `s2` is the squared residual scale s² = q / Σ q d² (zero for invalid data bins), so the iterated residual
    is relative: Σ s² d² = 1. `data` is channel-major (3, N), invalid bins zeroed."""

    wi: jax.Array  # (N, 3)
    wo: jax.Array  # (N, 3)
    s2: jax.Array  # (N,)
    data: jax.Array  # (3, N)


def target(mset: MeasurementSet, data) -> Target:
    """The data with its residual weights: q = w cos²θi / (3W) over valid bins (W = their Σw, so
    E² = Σ q (f_p − f)², docs/metric.md), s² = q / Σ q d²; invalid bins get zero weight and zero data."""
    valid = metrics.valid_mask(data)
    w = jnp.where(valid, mset.weight, 0.0)
    q = w * mset.cos_i**2 / (3.0 * jnp.sum(w))
    data = jnp.where(valid[:, None], data, 0.0)
    energy = jnp.sum(q[:, None] * data**2)
    return Target(mset.wi, mset.wo, q / jnp.where(energy > 0, energy, 1.0), data.T)


def every_kth_bin(tg: Target, k: int) -> Target:
    """Every k-th bin of `tg` (in MERL's flat order), for a cheaper estimate of the cost (e.g. to rank a
    grid of starts); the weights are not renormalised, so costs are comparable only with each other."""
    if k == 1:
        return tg
    return Target(tg.wi[::k], tg.wo[::k], tg.s2[::k], tg.data[:, ::k])


# ----------------------------------------------------------------------------------------------------------
# Linear albedos: exact small NNLS


def _subsets(k: int) -> np.ndarray:
    """All non-empty supports of k basis functions, as a (2^k − 1, k) 0/1 array."""
    return np.array([[(s >> j) & 1 for j in range(k)] for s in range(1, 2**k)], dtype=np.float64)


def nnls_small(gram, rhs):
    """argmin_{x ≥ 0} xᵀGx − 2bᵀx for small k (Lawson & Hanson 1974, Ch. 23, solved by enumerating supports).

    gram (..., k, k) symmetric PSD, rhs (..., k). Returns (x, cost) with cost = xᵀGx − 2bᵀx (≤ 0). Every NNLS
    optimum solves the unconstrained problem on its support, so the feasible support with the lowest cost is
    optimal; its JVP is the derivative of the solution on that support.
    """
    k = rhs.shape[-1]
    masks = jnp.asarray(_subsets(k))  # (S, k)
    ridge = 1e-13 * jnp.maximum(jnp.max(jnp.abs(jnp.diagonal(gram, axis1=-2, axis2=-1)), axis=-1), 1e-300)
    eye = jnp.eye(k)

    def solve(mask):
        outer = mask[:, None] * mask[None, :]
        g = gram * outer + eye * (1.0 - mask) + ridge[..., None, None] * eye
        b = rhs * mask
        x = jnp.linalg.solve(g, b[..., None])[..., 0] * mask
        cost = jnp.einsum("...i,...ij,...j->...", x, gram, x) - 2.0 * jnp.sum(rhs * x, axis=-1)
        feasible = jnp.all(x >= 0.0, axis=-1)
        return x, jnp.where(feasible, cost, jnp.inf)

    xs, costs = jax.vmap(solve)(masks)  # (S, ..., k), (S, ...)
    best = jnp.argmin(costs, axis=0)
    x = jnp.take_along_axis(xs, best[None, ..., None], axis=0)[0]
    cost = jnp.min(costs, axis=0)
    empty = cost > 0.0  # x = 0 (cost 0) beats every feasible support
    x = jnp.where(empty[..., None], 0.0, x)
    return x, jnp.where(empty, 0.0, cost)


# ----------------------------------------------------------------------------------------------------------
# The projected problem


class Projection:
    """A linear-in-albedo model with its shape params mapped from box coordinates u (`shape(u)` → dict).

    The methods take u (p,) and a `Target`; all are pure and jit/vmap-traceable."""

    def __init__(self, model: LinearModel, shape, p: int):
        self.model = model
        self.shape = shape
        self.p = p
        self.n_lobes = len(model.lobe_albedos) if model.has_lobe else 0
        self.n_diffuse = 1 if model.diffuse else 0
        k, n_l = self.n_diffuse + self.n_lobes, self.n_lobes
        self.k = k
        self.m = k + n_l * p + 1
        # selection matrices of the column layout [φ_0 (if diffuse), φ_1..φ_L, ∂φ_l/∂u_i (l-major), d]
        e_b = np.zeros((self.m, k))
        e_b[np.arange(k), np.arange(k)] = 1.0
        e_i = np.zeros((p, self.m, k))
        for i in range(p):
            for l in range(n_l):
                e_i[i, k + l * p + i, self.n_diffuse + l] = 1.0
        self._e_b, self._e_i = e_b, e_i

    # -- per-bin values ---------------------------------------------------------------------------------
    def lobes(self, shape, wi, wo):
        """The lobes per unit albedo at wi, wo (B, 3): (L, B, 3) (L = 0 for Lambert)."""
        n = wi.shape[0]
        if not self.n_lobes:
            return jnp.zeros((0, n, 3))
        lobes = self.model.lobe(shape, wi, wo)
        if lobes.ndim == 2:
            lobes = lobes[None]
        return jnp.broadcast_to(lobes, (self.n_lobes, n, 3))

    def values(self, shape, albedo, wi, wo):
        """Model values f = [kd/π] + Σ_l a_l ⊙ lobe_l at wi, wo: (N, 3), with albedo (K, 3) (kd first if the
        model has it). Unlike the model's `eval` the diffuse term is not masked to the upper hemisphere: every
        measurement-set bin is above it."""
        nd = self.n_diffuse
        f = jnp.einsum("lnc,lc->nc", self.lobes(shape, wi, wo), albedo[nd:])
        return f + albedo[0] / jnp.pi if nd else f

    def _lobe_columns(self, shape, wi, wo):
        """The lobes as columns: (L, B) when the model's lobes are the same in every channel, else (L, 3, B)."""
        lob = self.lobes(shape, wi, wo)
        return jnp.swapaxes(lob, -1, -2) if self.model.rgb_lobe else lob[..., 0]

    def lobes_and_tangents(self, u, wi, wo):
        """The lobe columns at u (`_lobe_columns`: (L, N), or (L, 3, N) for per-channel lobes) and their p
        forward-mode tangents ∂/∂u_i, a list of arrays of the same shape."""

        def lobes_of(uu):
            return self._lobe_columns(self.shape(uu), wi, wo)

        if not self.p:
            return lobes_of(u), []
        if self.model.rgb_lobe:  # an expensive lobe (He's series): its primal once, p tangents batched
            lob, tang = value_and_tangents(lobes_of, u)  # (L, 3, N), (L, 3, N, p)
            return lob, [tang[..., i] for i in range(self.p)]
        # p plain JVPs: XLA's unbatched tangent code is the faster one for the cheap lobes
        eye = jnp.eye(self.p, dtype=u.dtype)
        pairs = [jax.jvp(lobes_of, (u,), (eye[i],)) for i in range(self.p)]
        return pairs[0][0], [t for _, t in pairs]

    def _columns(self, u, tg: Target, derivs: bool):
        """The m columns of F, each (N,) (the same in every channel) or (3, N); without the derivative
        columns when `derivs` is False."""
        wi, wo = tg.wi, tg.wo
        basis = [jnp.full(wi.shape[:1], 1.0 / jnp.pi)] if self.n_diffuse else []
        if self.n_lobes:
            if not (derivs and self.p):
                basis += list(self._lobe_columns(self.shape(u), wi, wo))
            else:
                lob, tang = self.lobes_and_tangents(u, wi, wo)
                basis += list(lob) + [tang[i][l] for l in range(self.n_lobes) for i in range(self.p)]
        return basis + [tg.data]

    def moments(self, u, tg: Target, derivs: bool = True):
        """M (3, m, m) = Σ_b s_b² F_b F_bᵀ per channel. Without `derivs` only the basis and data entries are
        formed: M is then (3, K + 1, K + 1).

        The columns are whole-set arrays, not blocks in a `lax.scan`: XLA fuses each weighted product sum
        with the element-wise code that forms its columns and spreads these long loops over the cores (a
        scan over cache-sized blocks measured 2–4× slower on the 2-core CPU)."""
        return outer_sum(tg.s2, self._columns(u, tg, derivs))

    # -- reductions of the moments ----------------------------------------------------------------------
    def _albedo_system(self, mom):
        k = self.k
        return mom[:, :k, :k], mom[:, :k, -1], mom[:, -1, -1]

    def cost(self, u, tg: Target):
        """‖r‖² of the projected residual (relative: the data's Σ s² d² = 1), from one moment pass."""
        gram, rhs, dd = self._albedo_system(self.moments(u, tg, derivs=False))
        _, c = nnls_small(gram, rhs)
        return jnp.maximum(jnp.sum(dd + c), 0.0)

    def albedos(self, u, tg: Target):
        """The optimal non-negative albedos x (3, K) at u (kd first, then one per lobe)."""
        gram, rhs, _ = self._albedo_system(self.moments(u, tg, derivs=False))
        return nnls_small(gram, rhs)[0]

    def normal_equations(self, u, tg: Target):
        """(‖r‖², JᵀJ (p, p), Jᵀr (p,)) of the projected residual with its full Golub–Pereyra Jacobian."""
        mom = self.moments(u, tg, derivs=True)
        e_b, e_i = jnp.asarray(self._e_b), jnp.asarray(self._e_i)
        gram, rhs, _ = self._albedo_system(mom)
        x = nnls_small(gram, rhs)[0]  # (3, K)
        me = jnp.einsum("cmn,nk->cmk", mom, e_b)  # M E_b
        d_gram = jnp.einsum("imk,cml->cikl", e_i, me)
        d_gram = d_gram + jnp.swapaxes(d_gram, -1, -2)  # E_iᵀ M E_b + E_bᵀ M E_i
        d_rhs = jnp.einsum("imk,cm->cik", e_i, mom[:, :, -1])  # E_iᵀ M e_d

        def x_of(g, h):
            return nnls_small(g, h)[0]

        dx = jax.vmap(lambda dg, dh: jax.jvp(x_of, (gram, rhs), (dg, dh))[1], in_axes=(1, 1), out_axes=1)(
            d_gram, d_rhs
        )  # (3, p, K)
        e_d = jnp.zeros((self.m,)).at[-1].set(1.0)
        rho = jnp.einsum("mk,ck->cm", e_b, x) - e_d  # (3, m)
        alpha = jnp.einsum("imk,ck->cim", e_i, x) + jnp.einsum("mk,cik->cim", e_b, dx)  # (3, p, m)
        m_rho = jnp.einsum("cmn,cn->cm", mom, rho)
        cost = jnp.maximum(jnp.sum(rho * m_rho), 0.0)
        jtj = jnp.einsum("cim,cmn,cjn->ij", alpha, mom, alpha)
        jtr = jnp.einsum("cim,cm->i", alpha, m_rho)
        return cost, 0.5 * (jtj + jtj.T), jtr

    def residual(self, u, tg: Target):
        """The explicit relative residual s ⊙ (Φ(u) x(u) − d), (3N,) channel-major. For checks and for
        comparisons with solvers that need the long vector; the fitter itself uses `cost` and
        `compressed_residual`."""
        f = self.values(self.shape(u), self.albedos(u, tg).T, tg.wi, tg.wo)  # (N, 3)
        return (jnp.sqrt(tg.s2) * (f.T - tg.data)).ravel()

    def compressed_residual(self):
        """fn(u, tg) → r̃ (p + 1,) whose forward-mode Jacobian is J̃ = [R; 0] (see the module docstring):
        a residual with the same Gauss–Newton model as the full one, for optimistix's least-squares solvers."""
        return compressed_residual(self.normal_equations)


def compressed_residual(normal_equations):
    """fn(u, tg) → r̃ (p + 1,) with forward-mode Jacobian J̃ = [R; 0], from `normal_equations(u, tg)` →
    (‖r‖², JᵀJ, Jᵀr) (`compress`; the module docstring). Shared by `Projection` and
    `brdffit.fit.direct.DirectProblem`."""

    @jax.custom_jvp
    def fn(u, tg):
        return compress(*normal_equations(u, tg))[0]

    @fn.defjvp
    def fn_jvp(primals, tangents):
        u, tg = primals
        r, r_mat = compress(*normal_equations(u, tg))
        return r, jnp.concatenate([r_mat @ tangents[0], jnp.zeros((1,), u.dtype)])

    return fn


def value_and_tangents(fn, u):
    """(fn(u), ∂fn/∂u): `jax.linearize` (the primal and the tangent rule's partials once), then its linear map
    applied to the p basis vectors under `vmap`.

    Measured 2026-12-24 on the 2-core CPU: He's lobe (a custom JVP rule whose partials are formed once,
    brdffit.models.he) on the standard set, value + 3 tangents 0.412 → 0.237 s at (σ0, τ, η) = (0.7, 28, 1.5)
    and 0.685 → 0.479 s at (0.2207, 28, 1.5) against `jax.jacfwd`'s vmap of a JVP. He fits on five NBRDFs
    (default config, two alternating runs): 1.33× faster median, the same errors to the last bit and the same
    steps (benchmarks/RESULTS.md). Before He's rule existed the vmap of a JVP measured 1.8× faster than this."""
    value, linear = jax.linearize(fn, u)
    jac = jax.vmap(linear, out_axes=-1)(jnp.eye(u.shape[0], dtype=u.dtype))
    return value, jac


def outer_sum(s2, cols):
    """(C, m, m): Σ_b s2_b F_b F_bᵀ per channel from the m columns, each (B,) (channel-independent) or (C, B):
    m(m+1)/2 weighted sums of products, each over the bins (a product of two channel-independent columns is
    summed once and shared by the channels). C is the per-channel columns' (3; 1 for a one-channel problem,
    `brdffit.fit.log_residual`), 3 if every column is channel-independent."""
    channels = next((c.shape[0] for c in cols if c.ndim == 2), 3)
    m = len(cols)
    ws = [s2 * c for c in cols]
    out = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i, m):
            out[i][j] = out[j][i] = jnp.broadcast_to(jnp.sum(ws[i] * cols[j], axis=-1), (channels,))
    return jnp.stack([jnp.stack(row, axis=-1) for row in out], axis=-2)


def compress(cost, jtj, jtr):
    """(r̃, R) with RᵀR = JᵀJ, Rᵀ r̃[:p] = Jᵀr (on the range of JᵀJ) and ‖r̃‖² = cost."""
    lam, vec = jnp.linalg.eigh(jtj)
    lam = jnp.maximum(lam, 0.0)
    keep = lam > 1e-14 * jnp.maximum(jnp.max(lam, initial=0.0), 1e-300)
    root = jnp.sqrt(lam)
    z = jnp.where(keep, (vec.T @ jtr) / jnp.where(keep, root, 1.0), 0.0)
    rest = jnp.sqrt(jnp.maximum(cost - jnp.sum(z**2), 0.0))
    return jnp.concatenate([z, rest[None]]), root[:, None] * vec.T
