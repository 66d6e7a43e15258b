"""The least-squares solver: Levenberg–Marquardt on the box [0, 1]^p with a structured secant term
(docs/fitting.md, "Solver"), assembled from optimistix parts.

`optimistix` is pinned to 0.1.x (pyproject.toml): `DampedGaussNewton.step` reads the solver state's
`f_info`, `num_accepted_steps` and `first_step`, and `run_costs` its final `f_info` and `descent_state`, which are
internals of that minor version.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from brdffit.fit.varpro import COST_FLOOR


def _quiet(**kwargs):
    del kwargs


class _BoxState(eqx.Module):
    y: jax.Array
    jtj: jax.Array  # (p, p) Gauss–Newton matrix JᵀJ, active rows/columns removed
    grad: jax.Array  # (p,) Jᵀr, active entries removed
    free: jax.Array  # (p,) 1 for free coordinates, 0 for active ones
    s_term: jax.Array  # (p, p) secant estimate of S = Σ r_i ∇²r_i (full, not masked)
    grad_full: jax.Array  # (p,) Jᵀr at y, unmasked (for the next secant pair)
    started: jax.Array  # bool: y, grad_full hold a previous accepted point
    cost0: jax.Array  # ‖r‖² at the run's start point (its first evaluation; `run_costs`)


class BoxDescent(optx.AbstractDescent):
    """Levenberg–Marquardt steps (JᵀJ + S + λI)δ = −Jᵀr on the box [0, 1]^p, projected with an active set
    (Bertsekas 1982, "Projected Newton methods for optimization problems with simple constraints"), with a
    structured secant estimate S of the second-order part of the Hessian.

    Active set: coordinates on a bound whose gradient pushes outward are active; their rows and columns are
    removed, so the step of the free coordinates ignores them and theirs is exactly 0; the step is then clipped
    into the box. Without it the coupled step mis-steers the free coordinates whenever one sits on a bound
    (e.g. a Fresnel F0 at 1) and the solve crawls for hundreds of iterations.

    Secant term: the fits are large-residual problems (measured data is not in any model's range), where
    Gauss–Newton converges only linearly, at the rate ‖(JᵀJ)⁻¹S‖ with S = Σ r_i ∇²r_i (Dennis & Schnabel 1983,
    Thm 10.2.1; e.g. 0.35 for GGX on blue-acrylic: a dozen steps on the full set). As in NL2SOL (Dennis, Gay &
    Welsch 1981), S is learned from successive accepted points: with s = y₊ − y and the structured secant
    y# = Jᵀ₊r₊ − Jᵀr − Jᵀ₊J₊ s (≈ S s to first order), a symmetric rank-one update S ← S + vvᵀ/(vᵀs),
    v = y# − S s (Nocedal & Wright 2006, Eq. 6.24; skipped when |vᵀs| < 1e-8‖v‖‖s‖), so that after p
    independent steps the model Hessian JᵀJ + S is close to the true one and convergence is superlinear.
    A step uses JᵀJ + S only where JᵀJ + S + λI is positive definite on the free coordinates (then it is a
    descent direction); otherwise the plain Gauss–Newton matrix. The p × p system (p ≤ 3 shape params, a
    dozen in the Löw E2 stage) is solved directly; λ = 1/step_size comes from the trust-region search.
    `lower`/`upper` are the box (default [0, 1] for every coordinate; ±inf leaves a coordinate unbounded).
    """

    lower: object = 0.0
    upper: object = 1.0
    s_init: object = None  # (p, p) initial S (e.g. the one learned on the coarse set), default 0

    def init(self, y, f_info_struct):
        p = y.shape[0]
        zeros, square = jnp.zeros((p,), y.dtype), jnp.zeros((p, p), y.dtype)
        s0 = square if self.s_init is None else jnp.asarray(self.s_init, y.dtype)
        return _BoxState(y, square, zeros, jnp.ones((p,), y.dtype), s0, zeros, jnp.asarray(False),
                         jnp.asarray(jnp.nan, y.dtype))

    def query(self, y, f_info, state):
        jac = f_info.jac.as_matrix()  # (p + 1, p): the compressed residual's [R; 0] (brdffit.fit.varpro)
        grad = jac.T @ f_info.residual
        jtj = jac.T @ jac
        # secant pair from the previous accepted point
        s = y - state.y
        v = (grad - state.grad_full - jtj @ s) - state.s_term @ s
        den = v @ s
        update = state.started & (jnp.abs(den) > 1e-8 * jnp.linalg.norm(v) * jnp.linalg.norm(s))
        s_term = jnp.where(update, state.s_term + jnp.outer(v, v) / jnp.where(update, den, 1.0), state.s_term)
        s_term = jnp.where(jnp.all(jnp.isfinite(s_term)), s_term, 0.0)
        active = ((y <= self.lower) & (grad > 0.0)) | ((y >= self.upper) & (grad < 0.0))
        free = jnp.where(active, 0.0, 1.0).astype(y.dtype)
        mask = free[:, None] * free[None, :]
        cost0 = jnp.where(state.started, state.cost0, jnp.sum(f_info.residual**2))  # the first query is at y0
        return _BoxState(y, jtj * mask, grad * free, free, s_term, grad, jnp.asarray(True), cost0)

    def _matrix(self, lam, state):
        """The step's matrix at damping λ: JᵀJ + S + λ·diag where that is positive definite on the free
        coordinates, else JᵀJ + λ·diag (identity on the active ones)."""
        diag = jnp.diagonal(state.jtj)
        scale = jnp.maximum(diag, 1e-12 * jnp.maximum(jnp.max(diag), 1e-300))  # Marquardt's diag(JᵀJ) scaling
        a_gn = state.jtj + lam * jnp.diag(scale) + jnp.diag(1.0 - state.free)
        a_sec = a_gn + state.s_term * state.free[:, None] * state.free[None, :]
        use_sec = jnp.min(jnp.linalg.eigvalsh(a_sec)) > 1e-12 * jnp.max(jnp.abs(jnp.diagonal(a_gn)))
        return jnp.where(use_sec, a_sec, a_gn)

    def decrement(self, state):
        """The decrease of ‖r‖² that the step's quadratic model predicts at its undamped minimum, gᵀA⁻¹g with
        g = Jᵀr and A the matrix at λ = 0 (free coordinates); +inf where A is singular along g."""
        a = self._matrix(0.0, state)
        w, q = jnp.linalg.eigh(a)
        c2 = (q.T @ state.grad) ** 2
        tiny = 1e-14 * jnp.max(jnp.abs(w))
        terms = jnp.where(w > tiny, c2 / jnp.where(w > tiny, w, 1.0), jnp.where(c2 > 0.0, jnp.inf, 0.0))
        return jnp.sum(terms)

    def step(self, step_size, state):
        lam = jnp.where(step_size > 1e-300, 1.0 / jnp.maximum(step_size, 1e-300), 1e300)
        a = self._matrix(lam, state)
        delta = -jnp.linalg.solve(a, state.grad) * state.free
        ok = jnp.all(jnp.isfinite(delta))
        delta = jnp.where(ok, delta, 0.0)
        y_diff = jnp.clip(state.y + delta, self.lower, self.upper) - state.y
        return y_diff, optx.RESULTS.where(ok, optx.RESULTS.successful, optx.RESULTS.nonlinear_divergence)


class _TrustRegion(optx.ClassicalTrustRegion):
    """optimistix's classical trust-region update of step_size = 1/λ, started at `initial` instead of 1."""

    initial: float = 1.0

    def init(self, y, f_info_struct):
        state = super().init(y, f_info_struct)
        return eqx.tree_at(lambda s: s.step_size, state, jnp.asarray(self.initial, y.dtype))


class DampedGaussNewton(optx.AbstractGaussNewton):
    """Levenberg–Marquardt (Levenberg 1944; Marquardt 1963) on the box of the bounds, from optimistix parts:
    the projected active-set damped step of `BoxDescent` with optimistix's classical trust-region update of
    λ = 1/step_size (Gould et al. 2005 constants). Residuals are relative (`brdffit.fit.varpro.target`), so the
    tolerances and λ are scale-free.

    Termination (replacing optimistix's Cauchy rule, which asks every one of the ~3M residual components to
    change by less than atol + rtol·|r_i| and so keeps a large-residual fit crawling for tens of linearly
    converging steps after the cost has settled): stop after an accepted step that lowered ||r||² by at most
    rtol·||r||² and moved no coordinate by more than atol — the ftol/xtol rule of MINPACK's lmder
    (Moré 1978, "The Levenberg–Marquardt algorithm: implementation and theory", §8), both required. With `dtol`
    also after any non-first step at whose current point the quadratic model predicts at most dtol·||r||² left to
    gain (`BoxDescent.decrement`): near the optimum the trust-region ratio is rounding noise and the ftol/xtol rule
    waits for a lucky step through runs of rejections (docs/fitting.md, "Termination").
    """

    rtol: float  # MINPACK's ftol: relative decrease of the cost
    atol: float  # MINPACK's xtol: largest move of a (box) coordinate
    dtol: float | None = None  # stop where the model predicts at most dtol·‖r‖² left to gain (None: off)
    norm: Callable = optx.max_norm
    descent: BoxDescent = BoxDescent()
    search: optx.ClassicalTrustRegion = _TrustRegion()
    verbose: Callable = _quiet

    def step(self, fn, y, args, options, state, tags):
        y_new, new_state, aux = super().step(fn, y, args, options, state, tags)
        accepted = new_state.num_accepted_steps > state.num_accepted_steps
        cost_old = jnp.sum(state.f_info.residual**2)
        cost_new = jnp.sum(new_state.f_info.residual**2)
        # at a zero-residual optimum the cost (formed from moments, brdffit.fit.varpro) bottoms out at rounding noise
        small_f = (cost_old - cost_new <= self.rtol * cost_new) | (cost_new <= COST_FLOOR)
        small_y = jnp.max(jnp.abs(y_new - y), initial=0.0) <= self.atol
        terminate = accepted & ~state.first_step & small_f & small_y
        if self.dtol is not None:  # the model's own account of what is left, at the point the next step is made from
            terminate = terminate | (~state.first_step & (self.descent.decrement(new_state.descent_state)
                                                          <= self.dtol * cost_new))
        return y_new, eqx.tree_at(lambda s: s.terminate, new_state, terminate), aux


HIGH_CUTOFF = 0.75
INITIAL_STEP = 100.0


def solver(ftol: float, xtol: float, lower=0.0, upper=1.0, s_init=None, dtol=None) -> DampedGaussNewton:
    """The fitter's LM: ftol/xtol stop (MINPACK), box [lower, upper], optional initial secant term, optional
    stop on the model's predicted decrease (dtol)."""
    return DampedGaussNewton(
        rtol=ftol,
        atol=xtol,
        dtol=dtol,
        descent=BoxDescent(lower, upper, s_init),
        search=_TrustRegion(high_cutoff=HIGH_CUTOFF, initial=INITIAL_STEP),
    )


def run_costs(sol) -> tuple[jax.Array, jax.Array]:
    """(‖r‖² at the start point, ‖r‖² at the returned point) of a finished `DampedGaussNewton` run, from the
    solver's own evaluations there (the compressed residual's ‖r̃‖² = ‖r‖², brdffit.fit.varpro): no pass over
    the bins of its own. The start's is the first step's evaluation (always accepted), recorded by
    `BoxDescent.query`; the returned point's is the last accepted one's."""
    return sol.state.descent_state.cost0, jnp.sum(sol.state.f_info.residual**2)


def not_above_start(z, cost, z0, cost0):
    """(z, cost, False), or the start (z0, cost0, True) where the LM run ended above its start's cost (or at a
    non-finite one). optimistix's trust-region test accepts a step the Gauss–Newton model predicts to *raise*
    the cost when it rises by less than 0.01 of the predicted rise (possible for a step of JᵀJ + S, or one
    clipped into the box); measured on NBRDF brass, SGD's blue channel, the E2 refinement
    from the Ngan optimum climbed from 1.716e-4 to 2.203e-3 in 63 accepted steps and reported convergence
    (docs/fitting.md, "Solver"). A run never returns worse than where it began; `converged` is then False.
    "Above" means by more than rounding: 1e-9 of the start's cost, or COST_FLOOR at a zero-residual optimum (where
    a polish that starts at the optimum ends a few ulps away)."""
    worse = ~(cost <= cost0 + jnp.maximum(1e-9 * cost0, COST_FLOOR)) & jnp.isfinite(cost0)
    return jnp.where(worse, z0, z), jnp.where(worse, cost0, cost), worse
