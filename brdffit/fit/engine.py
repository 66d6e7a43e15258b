"""The fitting engine: Ngan-error-optimal parameters of a `kd/π + Σ ks_j·lobe_j` model for a batch of materials.

Method (DESIGN.md §7):

* Objective. The Ngan error (DESIGN §5) is E² = Σ_b Σ_c r_bc² with residuals
  r_bc = √(w_b / 3W) · cosθi_b · (f_p,c(b) − f_c(b)), W = Σ_b w_b over valid bins. Invalid data bins
  (negative / non-finite) get zero weight.
* Variable projection (Golub & Pereyra 1973, 2003; `brdffit.fit.varpro`). For fixed shape params the model is
  linear in the albedos (kd, ks_1, ...). They are solved in closed form per channel with non-negativity (an
  exact small NNLS) and only the 1–3 shape params are iterated on. Everything LM needs — ‖r‖², JᵀJ and Jᵀr of
  the projected residual with its full Golub–Pereyra Jacobian — is a quadratic form in a few weighted
  moments of the lobes, their forward-mode tangents and the data, formed in one pass over the bins; the
  solver sees an equivalent (p + 1)-long compressed residual, never the 3N-long one.
* Bounds. Each shape param lives in [lo, hi] as a function of a box coordinate u:
  θ = lo + (hi − lo)·u, or log θ = log lo + (log hi − log lo)·u for wide positive ranges, with the box
  coordinates u ∈ [0, 1] kept inside by a projected Levenberg–Marquardt step.
* Starts. The reduced cost is evaluated on a coarse grid of the shape params on a subsampled measurement set;
  Levenberg–Marquardt (optimistix, with the projected active-set step of `BoxDescent`) runs from
  the best few grid points on that subset, then the best is polished by LM on the full standard set.
* Batching. Materials are batched with `vmap` and the batch axis is sharded across all JAX devices.
* Honesty. Every result reports its Ngan error recomputed from the final params with `metrics.ngan_error`,
  the LM iterations, whether LM converged, which params ended at a bound, and NaN is reported, not hidden.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from brdffit import metrics
from brdffit.errors import FitError
from brdffit.fit.varpro import COST_FLOOR, Projection, Target, every_kth_bin, target
from brdffit.measure import MeasurementSet, measurement_set
from brdffit.models import LinearModel, Param, get_model

# ----------------------------------------------------------------------------------------------------------
# Parameter spaces


@dataclass(frozen=True)
class FitSpace:
    """How the fitter sees a model: its box coordinates u ∈ [0, 1]^p and how to map them to shape params.

    `params` are the iterated params (usually the model's shape params); `to_shape(values)` maps a dict of
    their values to the model's shape-param dict. `grid_points`, `n_starts` and `grid_bins` are the
    model's start strategy (`FitConfig` uses the first two when it leaves them at None).
    """

    params: tuple[Param, ...]
    to_shape: Callable[[dict], dict]
    canonical: Callable[[dict], dict] = staticmethod(lambda p: p)  # one representative of equivalent params
    grid_points: int = 48  # approximate number of grid points (spread over the shape dims)
    n_starts: int = 3  # LM runs from the best grid points
    grid_bins: int = 1  # the grid is scored on every grid_bins-th bin of the coarse set (1: all of them)


def _identity_space(model: LinearModel) -> FitSpace:
    return FitSpace(
        tuple(model.shape_params),
        lambda v: dict(v),
    )


def _lafortune_space(model: LinearModel) -> FitSpace:
    """Lafortune's lobe (DESIGN §4) is invariant to scaling (Cxy, Cz) together (the max(|Cz|,|Cxy|)^n
    normalisation cancels it), so only their direction is identifiable: fit ψ with (Cxy, Cz) = (cos ψ, sin ψ),
    ψ ∈ [0, π] (Cz ≥ 0), and report the unit-norm pair."""
    n = model.param("n")
    psi = Param("psi", 0.0, math.pi, 0.75 * math.pi, doc="direction of (cxy, cz)")

    def to_shape(v):
        return {"cxy": jnp.cos(v["psi"]), "cz": jnp.sin(v["psi"]), "n": v["n"]}

    return FitSpace((psi, n), to_shape)


def _two_lobe_space(model: LinearModel) -> FitSpace:
    """ggx2 is symmetric under swapping (α, ks) with (α2, ks2); report the sharper lobe first (α ≤ α2)."""
    base = _identity_space(model)

    def canonical(p):
        if p["alpha"] <= p["alpha2"]:
            return p
        return {**p, "alpha": p["alpha2"], "alpha2": p["alpha"], "ks": p["ks2"], "ks2": p["ks"]}

    return FitSpace(base.params, base.to_shape, canonical)


def _he_space(model: LinearModel) -> FitSpace:
    """He's (σ0, τ, η) with a denser start: in the series regime (ĝ ≤ 18) its lobe is a narrow diffraction
    peak whose position and width move with all three params, and the cost has many local minima. On the
    recovery targets (tests/test_fit.py) a 6³ grid with 3 LM runs finds the global minimum for 4 of 5, a 9³
    grid with 8 LM runs (from the grid's local minima first, `_start_order`) for all 5; the other models
    need neither. The 729 points are scored on every 8th bin of the coarse set (its lobe costs ~30× a GGX
    lobe per bin); the LM runs use the whole coarse set."""
    return dataclasses.replace(_identity_space(model), grid_points=200, n_starts=8, grid_bins=8)


_SPACES = {"lafortune": _lafortune_space, "ggx2": _two_lobe_space, "he": _he_space}


def fit_space(model: LinearModel) -> FitSpace:
    return _SPACES.get(model.name, _identity_space)(model)


def _is_log(p: Param) -> bool:
    return p.lower > 0 and p.upper / p.lower > 50.0


def _to_param(p: Param, u):
    """The param at box coordinate u ∈ [0, 1]: lo + (hi − lo) u, or log-linear for wide positive ranges.

    The solver keeps u in [0, 1] by projection (`BoxDescent`), so a param whose optimum lies on a bound stops
    exactly there; a smooth unconstrained transform (sigmoid, sine) instead makes Gauss–Newton chase the bound
    for hundreds of steps, because JᵀJ vanishes there while the true curvature does not."""
    u = jnp.clip(u, 0.0, 1.0)
    if _is_log(p):
        return jnp.exp(math.log(p.lower) + (math.log(p.upper) - math.log(p.lower)) * u)
    return p.lower + (p.upper - p.lower) * u


# ----------------------------------------------------------------------------------------------------------
# The projected problem


def space_shape(space: FitSpace, u) -> dict:
    """The model's shape params at box coordinates u."""
    return space.to_shape({p.name: _to_param(p, u[i]) for i, p in enumerate(space.params)})


def projection(model: LinearModel) -> Projection:
    """`model`'s variable projection (brdffit.fit.varpro) in the box coordinates of its `FitSpace`."""
    space = fit_space(model)
    return Projection(model, functools.partial(space_shape, space), len(space.params))


def named_params(proj: Projection, u, tg: Target) -> dict:
    """Full named params at box coordinates u: the shape params and the optimal albedos on `tg`."""
    out = dict(proj.shape(u))
    x = proj.albedos(u, tg)
    for i, name in enumerate(albedo_names(proj.model)):
        out[name] = x[:, i]
    return out


def _narrow_jacobian(fn):
    """fn(u, args) with a custom JVP that materialises the (M, p) Jacobian from p separate forward-mode passes
    and applies it as a matrix (used by the Löw E2 stage, whose log residuals are not linear in the albedos,
    so it iterates on the explicit long residual).

    Mathematically a no-op. It matters for speed: optimistix linearises the residual and lineax then pushes
    p basis tangents through it with `vmap`, and XLA's batched-tangent code for these long residuals is
    ~3× slower on CPU than p unbatched `jvp`s; with this rule the batched part is a (M, p) @ (p, ·) matmul,
    and its transpose (needed by the normal equations) is one too.
    """

    @jax.custom_jvp
    def f(u, args):
        return fn(u, args)

    @f.defjvp
    def f_jvp(primals, tangents):
        u, args = primals
        du = tangents[0]
        r = fn(u, args)
        eye = jnp.eye(u.shape[0], dtype=u.dtype)
        cols = [jax.jvp(lambda uu: fn(uu, args), (u,), (eye[k],))[1] for k in range(u.shape[0])]
        jac = jnp.stack(cols, axis=-1)
        return r, jac @ du

    return f


def albedo_names(model: LinearModel) -> tuple[str, ...]:
    """Names of the linear RGB params: kd first, then the lobe scales."""
    return ("kd",) + tuple(p.name for p in model.lobe_albedos)


# ----------------------------------------------------------------------------------------------------------
# Configuration and results


@dataclass(frozen=True)
class FitConfig:
    """Knobs of the fitter; the defaults are the ones every table in reports/ uses."""

    coarse_stride: tuple[int, int, int] = (1, 3, 6)  # (θh, θd, φd) subsampling for the grid and first LM
    grid_points: int | None = None  # approximate number of grid starts; None: the model's (FitSpace, 48 for most)
    n_starts: int | None = None  # LM runs from the best grid points; None: the model's (3 for most)
    max_steps: int = 200
    ftol: float = 1e-10  # stop when an accepted step lowers the cost ||r||² by less than ftol relative ...
    xtol: float = 1e-5  # ... and moves no box coordinate by more than xtol (see DampedGaussNewton)
    coarse_ftol: float = 1e-6  # the same rule, looser, for the LM runs on the coarse set (they only seed the polish)
    polish: bool = True  # final LM on the full measurement set
    full_stride: tuple[int, int, int] = (1, 1, 1)  # (1, 1, 1) is the standard set of DESIGN §5
    metric: str = "ngan"  # objective: "ngan" (DESIGN §5) or "low-e2" (Löw et al. 2012, log residuals)


@dataclass
class FitResult:
    """One (material, model) fit, in the form of a results.jsonl line (DESIGN §8)."""

    material: str
    model: str
    params: dict
    error: float
    seconds: float
    iterations: int
    converged: bool
    source: str = ""
    at_bound: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def to_json(self) -> dict:
        return {
            "material": self.material,
            "model": self.model,
            "params": self.params,
            "error": self.error,
            "seconds": self.seconds,
            "iterations": self.iterations,
            "converged": self.converged,
            "source": self.source,
            "at_bound": self.at_bound,
            "notes": self.notes,
        }


def _grid(space: FitSpace, total: int) -> np.ndarray:
    """A product grid of starts in box coordinates, spread evenly in each transformed axis."""
    d = len(space.params)
    if d == 0:
        return np.zeros((1, 0))
    # `total` per axis pair: 48 points for one param, ~10 per axis for two, 6 per axis for three (He's
    # σ, τ, η span decades; 4 per axis misses its narrow series-regime lobes)
    per = max(3, int(round((total * 2 ** (d - 1)) ** (1.0 / d))))
    axes = [np.linspace(0.02, 0.98, per) for _ in range(d)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)


def _start_order(costs, d: int):
    """Grid indices in the order LM starts are taken: the grid's local minima (no better neighbour along
    any axis, i.e. one point per basin the grid resolves) by cost, then every other point by cost.

    Taking the n best points outright tends to pick n neighbours in one basin; local minima first spreads
    the starts over distinct basins (for He, whose cost has many, the difference between finding the global
    minimum or not for some recovery targets)."""
    per = round(costs.shape[0] ** (1.0 / d))
    c = costs.reshape((per,) * d)
    padded = jnp.pad(c, 1, constant_values=jnp.inf)
    is_min = jnp.ones(c.shape, bool)
    for ax in range(d):
        for lo in (0, 2):
            idx = tuple(slice(lo, lo + per) if a == ax else slice(1, 1 + per) for a in range(d))
            is_min = is_min & (c <= padded[idx])
    return jnp.lexsort((costs, ~is_min.ravel()))


def start_grid(space: FitSpace, config: FitConfig) -> np.ndarray:
    """The grid of starts the fitter scores: the config's `grid_points`, or the model's when it is None."""
    return _grid(space, space.grid_points if config.grid_points is None else config.grid_points)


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
        return _BoxState(y, square, zeros, jnp.ones((p,), y.dtype), s0, zeros, jnp.asarray(False))

    def query(self, y, f_info, state):
        jac = f_info.jac.as_matrix()  # (M, p): p forward-mode columns (see _narrow_jacobian)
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
        return _BoxState(y, jtj * mask, grad * free, free, s_term, grad, jnp.asarray(True))

    def step(self, step_size, state):
        lam = jnp.where(step_size > 1e-300, 1.0 / jnp.maximum(step_size, 1e-300), 1e300)
        diag = jnp.diagonal(state.jtj)
        scale = jnp.maximum(diag, 1e-12 * jnp.maximum(jnp.max(diag), 1e-300))  # Marquardt's diag(JᵀJ) scaling
        a_gn = state.jtj + lam * jnp.diag(scale) + jnp.diag(1.0 - state.free)
        a_sec = a_gn + state.s_term * state.free[:, None] * state.free[None, :]
        use_sec = jnp.min(jnp.linalg.eigvalsh(a_sec)) > 1e-12 * jnp.max(jnp.abs(jnp.diagonal(a_gn)))
        a = jnp.where(use_sec, a_sec, a_gn)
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
    (Moré 1978, "The Levenberg–Marquardt algorithm: implementation and theory", §8), both required.
    """

    rtol: float  # MINPACK's ftol: relative decrease of the cost
    atol: float  # MINPACK's xtol: largest move of a (box) coordinate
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
        return y_new, eqx.tree_at(lambda s: s.terminate, new_state, terminate), aux


HIGH_CUTOFF = 0.75
INITIAL_STEP = 100.0


def _solver(config: FitConfig, lower=0.0, upper=1.0, ftol=None, s_init=None):
    ftol = config.ftol if ftol is None else ftol
    return DampedGaussNewton(
        rtol=ftol,
        atol=config.xtol,
        descent=BoxDescent(lower, upper, s_init),
        search=_TrustRegion(high_cutoff=HIGH_CUTOFF, initial=INITIAL_STEP),
    )


def _solve(proj: Projection, u0, tg: Target, config: FitConfig, ftol=None, s_init=None):
    """LM from u0 on the compressed residual (brdffit.fit.varpro); returns (u, cost ||r||², steps, converged, S)
    with S the final secant term of BoxDescent."""
    sol = optx.least_squares(
        proj.compressed_residual(),
        _solver(config, ftol=ftol, s_init=s_init),
        u0,
        args=tg,
        max_steps=config.max_steps,
        throw=False,
    )
    ok = sol.result == optx.RESULTS.successful
    return sol.value, proj.cost(sol.value, tg), sol.stats["num_steps"], ok, sol.state.descent_state.s_term


def _fit_low_e2(proj: Projection, u, params, data, mset: MeasurementSet, config: FitConfig):
    """Refine all params (albedos included) for Löw et al. 2012's E2 (log residuals ln(1 + f cosθi)).

    E2 is not linear in the albedos, so variable projection does not apply: start from the Ngan-optimal
    params and run LM on z = (u, √albedos) (the square keeps albedos non-negative, smoothly).
    """
    valid = metrics.valid_mask(data)
    w = jnp.where(valid, mset.weight, 0.0)
    sq = jnp.sqrt(w / (3.0 * jnp.sum(w)))
    target = jnp.log1p(jnp.where(valid[:, None], data, 0.0) * mset.cos_i[:, None])
    names = albedo_names(proj.model)
    k = len(names)
    z0 = jnp.concatenate([u, jnp.sqrt(jnp.stack([params[nm] for nm in names]).ravel())])

    def split(z):
        albedo = (z[u.shape[0] :] ** 2).reshape(k, 3)
        return proj.shape(z[: u.shape[0]]), albedo

    def residual(z, _):
        shape, albedo = split(z)
        f = proj.values(shape, albedo, mset.wi, mset.wo)
        return (sq[:, None] * (jnp.log1p(jnp.maximum(f, 0.0) * mset.cos_i[:, None]) - target)).ravel()

    p = u.shape[0]
    lower = jnp.concatenate([jnp.zeros(p), jnp.full(3 * k, -jnp.inf)])
    upper = jnp.concatenate([jnp.ones(p), jnp.full(3 * k, jnp.inf)])
    sol = optx.least_squares(
        _narrow_jacobian(residual), _solver(config, lower, upper), z0, max_steps=config.max_steps, throw=False
    )
    shape, albedo = split(sol.value)
    out = dict(shape)
    for i, nm in enumerate(names):
        out[nm] = albedo[i]
    return out, sol.stats["num_steps"], sol.result == optx.RESULTS.successful


@functools.lru_cache(maxsize=64)
def _batch_fitter(model_name: str, config: FitConfig):
    """The jitted batch fit of one model, compiled once per (model, config, data shapes).

    Signature: (data_c (M,Nc,3), data_f (M,N,3), mset_c, mset_f) -> (u, steps, converged, params, error).
    The measurement sets are arguments, not closed-over constants, so they are not baked into the program.
    """
    model = get_model(model_name)
    space = fit_space(model)
    grid = start_grid(space, config)
    n_starts = space.n_starts if config.n_starts is None else config.n_starts
    d = grid.shape[1]

    def one(data_c, data_f, mset_c, mset_f):
        proj = projection(model)
        tg_c, tg_f = target(mset_c, data_c), target(mset_f, data_f)
        if d == 0:
            u, n, conv = jnp.zeros((0,)), jnp.asarray(0), jnp.asarray(True)
        else:
            g = jnp.asarray(grid)
            tg_g = every_kth_bin(tg_c, space.grid_bins)
            costs = jax.lax.map(lambda u: proj.cost(u, tg_g), g)
            costs = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
            starts = g[_start_order(costs, d)[: min(n_starts, g.shape[0])]]
            # lax.map, not vmap: a batched while_loop runs every start for the longest one's steps
            us, cs, steps, ok, ss = jax.lax.map(lambda u0: _solve(proj, u0, tg_c, config, config.coarse_ftol), starts)
            cs = jnp.where(jnp.isfinite(cs), cs, jnp.inf)
            best = jnp.argmin(cs)
            u, n, conv = us[best], steps[best], ok[best]
            if config.polish:  # seeded with the coarse set's S (both sets' costs are normalised alike)
                u2, cost2, n2, conv2, _ = _solve(proj, u, tg_f, config, s_init=ss[best])
                take = jnp.isfinite(cost2)
                u = jnp.where(take, u2, u)
                n = n + n2
                conv = jnp.where(take, conv2, False)
        params = named_params(proj, u, tg_f)
        if config.metric == "low-e2":
            params, n2, conv = _fit_low_e2(proj, u, params, data_f, mset_f, config)
            n = n + n2
        # the table's number: recomputed from the final params through the model's own eval (not the residual)
        error = metrics.ngan_error(model.eval(model.params_from(params), mset_f.wi, mset_f.wo), data_f, mset_f)
        return u, n, conv, params, error

    def batch(data_c, data_f, mset_c, mset_f):
        if len(jax.devices()) > 1:  # vmap, so the sharded material axis is partitioned across devices
            return jax.vmap(one, in_axes=(0, 0, None, None))(data_c, data_f, mset_c, mset_f)
        return jax.lax.map(lambda d: one(d[0], d[1], mset_c, mset_f), (data_c, data_f))

    return jax.jit(batch), space


def _device_put_batch(x):
    """Shard the leading (material) axis across all devices (a no-op on one device)."""
    devices = jax.devices()
    if len(devices) == 1:
        return jnp.asarray(x)
    mesh = jax.sharding.Mesh(np.array(devices), ("m",))
    spec = jax.sharding.PartitionSpec("m", *([None] * (np.ndim(x) - 1)))
    return jax.device_put(x, jax.sharding.NamedSharding(mesh, spec))


def _pad_batch(x, m):
    """Pad the material axis to a multiple of the device count (repeating the last material)."""
    n = len(jax.devices())
    pad = (-m) % n
    if pad:
        x = np.concatenate([x, np.repeat(x[-1:], pad, axis=0)], axis=0)
    return x


def fit_arrays(
    model_name: str,
    data_coarse,
    data_full,
    mset_coarse: MeasurementSet,
    mset_full: MeasurementSet,
    config: FitConfig = FitConfig(),
) -> list[dict]:
    """Fit one model to a batch of materials given their values on the coarse and full sets.

    data_coarse (M, Nc, 3), data_full (M, N, 3): NaN marks invalid bins. Returns one dict per material with
    `params` (plain floats / RGB lists), `error` (Ngan error), `iterations`, `converged`, `at_bound`, `notes`.
    """
    model = get_model(model_name)
    if not isinstance(model, LinearModel):
        raise FitError(f"model {model_name!r} is not a kd/π + ks·lobe model; it can be evaluated but not fitted")
    data_coarse = np.asarray(data_coarse, dtype=np.float64)
    data_full = np.asarray(data_full, dtype=np.float64)
    m = data_full.shape[0]
    for i in range(m):
        if not np.any(np.asarray(metrics.valid_mask(data_full[i]))):
            raise FitError(f"material #{i}: every bin of the data is invalid (negative or non-finite)")
    fitter, space = _batch_fitter(model_name, config)
    dc = _device_put_batch(_pad_batch(data_coarse, m))
    dfull = _device_put_batch(_pad_batch(data_full, m))
    u, steps, conv, params, errors = jax.block_until_ready(fitter(dc, dfull, mset_coarse, mset_full))
    u, steps, conv, errors = (np.asarray(a)[:m] for a in (u, steps, conv, errors))
    params = {k: np.asarray(v)[:m] for k, v in params.items()}
    out = []
    for i in range(m):
        p = {k: params[k][i] for k in params}
        named = {}
        for prm in model.params:
            v = np.asarray(p[prm.name], dtype=np.float64)
            named[prm.name] = [float(x) for x in v] if prm.rgb else float(v)
        named = space.canonical(named)
        error = float(errors[i])
        at_bound = []
        for j, prm in enumerate(space.params):
            if u[i][j] < 1e-6 or u[i][j] > 1 - 1e-6:
                at_bound.append(prm.name)
        notes = []
        if not np.isfinite(error) or any(not np.all(np.isfinite(np.asarray(v))) for v in named.values()):
            notes.append("nan")
        if at_bound:
            notes.append("at bound: " + ", ".join(at_bound))
        if config.metric != "ngan":
            notes.append(f"minimised {config.metric}")
        out.append(
            {
                "params": named,
                "error": error,
                "iterations": int(steps[i]),
                "converged": bool(conv[i]) and "nan" not in notes,
                "at_bound": at_bound,
                "notes": notes,
            }
        )
    return out


def sample_materials(materials: Sequence, config: FitConfig = FitConfig()):
    """The materials' values on the coarse and full measurement sets: (data_c (M,Nc,3), data_f (M,N,3)).

    Sampling (an NBRDF forward pass, a MERL lookup) is done once per material and shared by every model."""
    mset_c, mset_f = measurement_set(config.coarse_stride), measurement_set(config.full_stride)
    data_c = np.stack([np.asarray(mat.sample(mset_c)) for mat in materials])
    data_f = np.stack([np.asarray(mat.sample(mset_f)) for mat in materials])
    return data_c, data_f


def fit_sampled(materials: Sequence, data_c, data_f, model_name: str, config: FitConfig = FitConfig()):
    """Fit `model_name` to materials already sampled by `sample_materials`; returns FitResults."""
    mset_c, mset_f = measurement_set(config.coarse_stride), measurement_set(config.full_stride)
    t0 = time.perf_counter()
    rows = fit_arrays(model_name, data_c, data_f, mset_c, mset_f, config)
    seconds = (time.perf_counter() - t0) / len(materials)
    return [
        FitResult(material=mat.name, model=model_name, seconds=seconds, source=mat.source, **row)
        for mat, row in zip(materials, rows, strict=True)
    ]


def fit_materials(materials: Sequence, model_name: str, config: FitConfig = FitConfig()) -> list[FitResult]:
    """Fit `model_name` to `materials` (brdffit.data.sources.Material) as one batch; returns FitResults."""
    data_c, data_f = sample_materials(materials, config)
    return fit_sampled(materials, data_c, data_f, model_name, config)


def fit_material(material, model_name: str, config: FitConfig = FitConfig()) -> FitResult:
    """Fit one model to one material."""
    return fit_materials([material], model_name, config)[0]
