"""Löw et al. 2012's E2 objective as a least-squares problem over every parameter, from fused moments.

E2 (docs/metric.md, `brdffit.metrics.low_e2`) is the weighted RMS of the log residuals

    r_bc = √(w_b / 3W) · (ln(1 + f_c(b) cosθi_b) − ln(1 + d_c(b) cosθi_b))

over valid bins (W their Σw). It is not linear in the albedos, so variable projection does not apply: the
fitter refines the Ngan-optimal params with LM on z = (u, y), the model's box coordinates u and y = √albedo per
channel (albedo = y², non-negative and smooth; y unbounded). Löw et al. 2012, "BRDF models for accurate and
efficient rendering of glossy surfaces", ACM TOG 31(1), §5.

Normal equations. With g = cosθi / (1 + f cosθi) (zero where f ≤ 0, where the residual is clamped) the Jacobian
columns are

    ∂r/∂u_i   = s·g·∂f/∂u_i                       (every channel),
    ∂r/∂y_jc  = s·g·B_j · 2y_jc                   (channel c only; B_j the j-th basis: 1/π or a lobe),

so per channel c the moments M_c = Σ_b s_b² F F ᵀ of F = [g ∂f/∂u_1 … g ∂f/∂u_p, g B_0 … g B_{K−1}, r] give
‖r‖², JᵀJ and Jᵀr exactly (each y_jc column is the channel-c basis column scaled by 2y_jc). ∂f/∂u_i needs the
lobes and their p forward-mode tangents, the pass variable projection makes (`Projection.lobes_and_tangents`),
and the rest is element-wise: one fused pass per step instead of p + 3K forward passes through the whole model.
The solver sees the (n + 1)-long compressed residual of `brdffit.fit.varpro.compressed_residual`.

One channel. A separable model's channel fit (`brdffit.fit.channels`) has three equal channels: the same lobe and
the data's channel c in each. Its E2 problem is solved as a one-channel problem (`channels=1`): weights
s² = w/W (three times the three-channel ones, so ‖r‖² is the same), y′ = √3·y for the one channel (albedo =
y′²/3). The map z′ = (u, y′) → z = (u, y′/√3, y′/√3, y′/√3) is an isometry onto the equal-channel points, on
which the three-channel ‖r‖², Jᵀr and the restriction of JᵀJ are the one-channel ones; so each LM step
(JᵀJ + S + λI)δ = −Jᵀr, its trust-region ratio and stopping tests are the same, and the iterates are the
three-channel ones (to rounding), for a third of the column work per step.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optimistix as optx

from brdffit import metrics
from brdffit.fit.direct import DirectProblem
from brdffit.fit.solver import not_above_start, run_costs, solver
from brdffit.fit.varpro import Projection, compressed_residual, outer_sum
from brdffit.measure import MeasurementSet


class LogTarget(NamedTuple):
    """A material's data for the E2 objective (a pytree): s² = w/(3W) over valid bins (zero elsewhere; w/W for
    one channel), the cosine and the log target ln(1 + d cosθi) (C, N) (zero on invalid bins)."""

    wi: jax.Array  # (N, 3)
    wo: jax.Array  # (N, 3)
    s2: jax.Array  # (N,)
    cos_i: jax.Array  # (N,)
    log_data: jax.Array  # (C, N)


def log_target(mset: MeasurementSet, data, channels: int = 3) -> LogTarget:
    """The E2 weights and log target of `data` (N, 3) on `mset` (invalid bins weighted zero). With
    `channels=1` (data with three equal channels, a channel fit's) the one-channel target of the module
    docstring: its first channel, weights s² = w/W."""
    valid = metrics.valid_mask(data)
    w = jnp.where(valid, mset.weight, 0.0)
    d = jnp.where(valid[:, None], data, 0.0)[:, :channels]
    s2 = w / (channels * jnp.sum(w))
    return LogTarget(mset.wi, mset.wo, s2, mset.cos_i, jnp.log1p(d * mset.cos_i[:, None]).T)


def every_kth_log_bin(lt: LogTarget, k: int) -> LogTarget:
    """Every k-th bin of `lt` (as `brdffit.fit.varpro.every_kth_bin` for a `Target`): a cheaper estimate of the
    cost, e.g. to rank a grid of starts; the weights are not renormalised, so costs compare only with each other."""
    if k == 1:
        return lt
    return LogTarget(lt.wi[::k], lt.wo[::k], lt.s2[::k], lt.cos_i[::k], lt.log_data[:, ::k])


class LogProblem:
    """The E2 problem of a fitter problem (`Projection` or `DirectProblem`) in z = (u (p), y (K·C, albedo-major,
    channel-minor)); `params(z)` gives the named params. C = `channels`: 3, or 1 for a `Projection` whose three
    channels are equal (the module docstring; its targets from `log_target(..., channels=1)`). Pure and
    traceable."""

    def __init__(self, problem: Projection | DirectProblem, albedo_names: tuple[str, ...], channels: int = 3):
        one_ok = isinstance(problem, Projection) and not problem.model.rgb_lobe
        if channels not in (1, 3) or (channels == 1 and not one_ok):
            raise ValueError(f"LogProblem: channels={channels} (3, or 1 for a Projection with equal channels)")
        self.problem = problem
        self.names = albedo_names
        self.p = problem.p
        self.k = len(albedo_names)
        self.c = channels
        self.n = self.p + channels * self.k
        self._scale = channels / 3.0  # albedo = scale·y²

    def start(self, u, params) -> jax.Array:
        """z at box coordinates u and the (Ngan-optimal) albedos in `params`."""
        ys = [jnp.sqrt(jnp.maximum(params[nm][: self.c], 0.0) / self._scale) for nm in self.names]
        return jnp.concatenate([u] + ys)

    def bounds(self):
        """(lower, upper) of z: the box for u, none for y."""
        lower = jnp.concatenate([jnp.zeros(self.p), jnp.full(self.c * self.k, -jnp.inf)])
        upper = jnp.concatenate([jnp.ones(self.p), jnp.full(self.c * self.k, jnp.inf)])
        return lower, upper

    def _split(self, z):
        return z[: self.p], z[self.p :].reshape(self.k, self.c)

    def _albedo(self, y):
        return self._scale * y**2  # (K, C)

    def params(self, z) -> dict:
        """The named params at z (shape params and albedos (3,) each)."""
        u, y = self._split(z)
        out = dict(self.problem.shape(u))
        albedo = jnp.broadcast_to(self._albedo(y), (self.k, 3))
        for j, nm in enumerate(self.names):
            out[nm] = albedo[j]
        return out

    def _value_columns(self, z, tg: LogTarget):
        """(f (C, N), [∂f/∂u_i (C, N)], [B_j (N,) or (C, N)]) at z."""
        u, y = self._split(z)
        prob = self.problem
        if isinstance(prob, DirectProblem):
            eye = jnp.eye(self.p, dtype=z.dtype)
            fn = lambda uu: prob.model.eval(prob.shape(uu), tg.wi, tg.wo).T  # noqa: E731
            pairs = [jax.jvp(fn, (u,), (eye[i],)) for i in range(self.p)]
            return (pairs[0][0] if pairs else fn(u)), [t for _, t in pairs], []
        albedo = self._albedo(y)  # (K, C)
        lob, tangents = prob.lobes_and_tangents(u, tg.wi, tg.wo)  # (L, [3,] N), p × (L, [3,] N)
        nd = prob.n_diffuse
        basis = ([jnp.full(tg.wi.shape[:1], 1.0 / jnp.pi)] if nd else []) + list(lob)

        def combine(cols):  # Σ_l a_l ⊙ col_l over the lobes, (C, N); a lobe column (N,) or (C, N)
            return sum(albedo[nd + l][:, None] * c for l, c in enumerate(cols))

        f = combine(list(lob))
        if nd:
            f = f + albedo[0][:, None] / jnp.pi
        return f, [combine(list(t)) for t in tangents], basis

    def residual(self, z, tg: LogTarget):
        """The explicit E2 residual (CN,), channel-major (for checks)."""
        u, y = self._split(z)
        albedo = jnp.broadcast_to(self._albedo(y), (self.k, 3))
        f = self.problem.values(self.problem.shape(u), albedo, tg.wi, tg.wo).T[: self.c]
        r = jnp.log1p(jnp.maximum(f, 0.0) * tg.cos_i) - tg.log_data
        return (jnp.sqrt(tg.s2) * r).ravel()

    def normal_equations(self, z, tg: LogTarget):
        """(‖r‖², JᵀJ (n, n), Jᵀr (n,)) from the per-channel moments (module docstring)."""
        _, y = self._split(z)
        f, df, basis = self._value_columns(z, tg)
        h = jnp.maximum(f, 0.0) * tg.cos_i
        r = jnp.log1p(h) - tg.log_data
        g = jnp.where(f > 0.0, tg.cos_i / (1.0 + h), 0.0)  # (C, N)
        cols = [g * c for c in df] + [g * b for b in basis] + [r]
        nc = self.c
        mom = outer_sum(tg.s2, cols)  # (C, m, m), m = p + K + 1
        p, k, n = self.p, self.k, self.n
        m = p + k + 1
        # per channel c: the (m, n + 1) map from its moment columns to the columns of z (and r)
        q = jnp.zeros((nc, m, n + 1), z.dtype)
        q = q.at[:, jnp.arange(p), jnp.arange(p)].set(1.0)
        for j in range(k):
            for c in range(nc):
                q = q.at[c, p + j, p + nc * j + c].set(2.0 * self._scale * y[j, c])
        q = q.at[:, m - 1, n].set(1.0)
        ext = jnp.einsum("cmi,cmk,ckj->ij", q, mom, q)
        return ext[n, n], 0.5 * (ext[:n, :n] + ext[:n, :n].T), ext[:n, n]

    def compressed_residual(self):
        """fn(z, tg) → r̃ (n + 1,) with the Gauss–Newton model of the E2 residual (`varpro.compressed_residual`)."""
        return compressed_residual(self.normal_equations)


def refine_e2(lp: LogProblem, z0, tg: LogTarget, ftol, xtol, max_steps, dtol=None):
    """LM on E2 from z0 on `tg`: returns (z, steps, converged); z0 itself (not converged) where the run ended at
    a higher (or non-finite) E2 than its start (`brdffit.fit.solver.not_above_start`)."""
    lower, upper = lp.bounds()
    lm = solver(ftol, xtol, lower, upper, dtol=dtol)
    sol = optx.least_squares(lp.compressed_residual(), lm, z0, args=tg, max_steps=max_steps, throw=False)
    cost0, cost = run_costs(sol)
    z, _, worse = not_above_start(sol.value, cost, z0, cost0)
    return z, sol.stats["num_steps"], (sol.result == optx.RESULTS.successful) & ~worse
