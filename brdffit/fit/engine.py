"""The fitting engine: error-optimal parameters of a `[kd/π] + Σ a_j·lobe_j` model for a batch of materials.

Method (docs/fitting.md):

* Objective. The Ngan error (docs/metric.md) is E² = Σ_b Σ_c r_bc² with residuals
  r_bc = √(w_b / 3W) · cosθi_b · (f_p,c(b) − f_c(b)), W = Σ_b w_b over valid bins. Invalid data bins
  (negative / non-finite) get zero weight.
* Variable projection (Golub & Pereyra 1973, 2003; `brdffit.fit.varpro`). For fixed shape params the model is
  linear in the albedos (kd, ks_1, ...). They are solved in closed form per channel with non-negativity (an
  exact small NNLS) and only the shape params are iterated on. Everything LM needs — ‖r‖², JᵀJ and Jᵀr of
  the projected residual with its full Golub–Pereyra Jacobian — is a quadratic form in a few weighted
  moments of the lobes, their forward-mode tangents and the data, formed in one pass over the bins; the
  solver sees an equivalent (p + 1)-long compressed residual, never the 3N-long one.
* Coordinates (`brdffit.fit.space`): the model's `FitSpace` (its own, or its shape params) in box
  coordinates u ∈ [0, 1], kept inside by the projected Levenberg–Marquardt step of `brdffit.fit.solver`.
* Starts. The reduced cost is evaluated on a coarse grid of the fit params on a subsampled measurement set;
  LM runs from the best few grid points (local minima first) on that subset, then the best is polished by LM
  on the full standard set.
* Batching. Materials are mapped over one device, or `vmap`ped and sharded across several.
* Honesty. Every result reports its Ngan error recomputed from the final params with `metrics.ngan_error`,
  the LM iterations, whether LM converged, which model params ended at a bound, and NaN is reported, not hidden.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from brdffit import metrics
from brdffit.errors import FitError
from brdffit.fit import channels
from brdffit.fit import space as fs
from brdffit.fit.direct import DirectProblem
from brdffit.fit.log_residual import LogProblem, every_kth_log_bin, log_target, refine_e2
from brdffit.fit.solver import not_above_start, run_costs, solver
from brdffit.fit.varpro import Projection, Target, every_kth_bin, target
from brdffit.measure import MeasurementSet, measurement_set
from brdffit.measure_aniso import anisotropic_set
from brdffit.models import LinearModel, Model, get_model
from brdffit.precision import enable_x64, require_x64
from brdffit.terms.ndf_after_ngan import coarse_tables

#: Tabulated Smith Λ (EPD, Student-t; `brdffit.terms.ndf_after_ngan.coarse_tables`) in the stages that only rank
#: and seed starts: the start grid with 1/32 of the table nodes (≲ 3e-5 on 1 + Λ), the coarse LM runs with 1/8
#: (≲ 1e-7); the polish, the albedos and the reported errors use the full tables. A no-op for every other model.
GRID_TABLE_DIVISOR, COARSE_TABLE_DIVISOR = 32, 8

# ----------------------------------------------------------------------------------------------------------
# The projected problem


def projection(model: Model) -> Projection | DirectProblem:
    """The problem the fitter iterates on, in the box coordinates of the model's `FitSpace`: the variable
    projection of a linear-in-albedo model (brdffit.fit.varpro), else the direct residual of a plain model
    with a space over all its params (brdffit.fit.direct)."""
    space = fs.fit_space(model)
    shape = functools.partial(fs.space_shape, space)
    if isinstance(model, LinearModel):
        return Projection(model, shape, fs.n_coordinates(space))
    return DirectProblem(model, shape, fs.n_coordinates(space))


def albedo_names(model: Model) -> tuple[str, ...]:
    """Names of the linear RGB params in the fitter's order (kd first if the model has it; none for a
    plain model)."""
    return model.albedo_names


def named_params(proj: Projection, u, tg: Target) -> dict:
    """Full named params at box coordinates u: the shape params and the optimal albedos on `tg`."""
    out = dict(proj.shape(u))
    x = proj.albedos(u, tg)
    for i, name in enumerate(albedo_names(proj.model)):
        out[name] = x[:, i]
    return out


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
    full_stride: tuple[int, int, int] = (1, 1, 1)  # (1, 1, 1) is the standard set (docs/metric.md)
    metric: str = "ngan"  # objective: "ngan" (docs/metric.md) or "low-e2" (Löw et al. 2012, log residuals)
    # the 4-D sets over (θh, φh, θd, φd) instead of the isotropic ones (brdffit.measure_aniso; the strides above
    # are then unused): for anisotropic models and targets; a resolution name or (n_th, n_ph, n_td, n_pd)
    anisotropic: bool = False
    coarse_resolution: str | tuple = "coarse"
    full_resolution: str | tuple = "standard"


def config_sets(config: FitConfig) -> tuple[MeasurementSet, MeasurementSet]:
    """The (coarse, full) measurement sets of a config: isotropic sets at its strides, or the 4-D sets at its
    resolutions when `anisotropic`."""
    if config.anisotropic:
        return anisotropic_set(config.coarse_resolution), anisotropic_set(config.full_resolution)
    return measurement_set(config.coarse_stride), measurement_set(config.full_stride)


def pair_config(config: FitConfig, model, material) -> FitConfig:
    """The config of one (material, model) pair: the 4-D sets (`FitConfig.anisotropic`) when the model or the
    material is anisotropic, so that every model fitted to an anisotropic target is scored on one 4-D set and an
    anisotropic model never sees the isotropic set (where φh = 0 leaves its second roughness unconstrained)."""
    model = get_model(model) if isinstance(model, str) else model
    if config.anisotropic or not (model.anisotropic or getattr(material, "anisotropic", False)):
        return config
    return replace(config, anisotropic=True)


@dataclass
class FitResult:
    """One (material, model) fit, in the form of a results.jsonl line (docs/formats.md): `error` is the Ngan
    error and `e2` Löw's E2 of the final params, both on the fit's full set (the standard set by default)."""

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
    e2: float | None = None

    def to_json(self) -> dict:
        return {
            "material": self.material,
            "model": self.model,
            "params": self.params,
            "error": self.error,
            "e2": self.e2,
            "seconds": self.seconds,
            "iterations": self.iterations,
            "converged": self.converged,
            "source": self.source,
            "at_bound": self.at_bound,
            "notes": self.notes,
        }


def start_grid(space, config: FitConfig) -> np.ndarray:
    """The grid of starts the fitter scores: the config's `grid_points`, or the model's when it is None."""
    return fs.grid(space, space.grid_points if config.grid_points is None else config.grid_points)


def _solve(proj: Projection, u0, tg: Target, config: FitConfig, ftol=None, s_init=None, dtol=None):
    """LM from u0 on the compressed residual (brdffit.fit.varpro); returns (u, cost ||r||², steps, converged,
    S) with S the final secant term of the solver's descent and the cost the solver's own (`run_costs`)."""
    sol = optx.least_squares(
        proj.compressed_residual(),
        solver(config.ftol if ftol is None else ftol, config.xtol, s_init=s_init, dtol=dtol),
        u0,
        args=tg,
        max_steps=config.max_steps,
        throw=False,
    )
    ok = sol.result == optx.RESULTS.successful
    cost0, cost = run_costs(sol)
    u, cost, worse = not_above_start(sol.value, cost, u0, cost0)
    return u, cost, sol.stats["num_steps"], ok & ~worse, sol.state.descent_state.s_term


def _coarse_run(proj, u0, tg: Target, config: FitConfig):
    """A coarse-set LM run (`_solve` at `coarse_ftol`), its end ranked by `proj.cost` there: the starts' runs often
    end at one minimum, where the solver's ‖r̃‖² and the projection's cost differ in the last digits, so the ranking
    takes one formula for all (one pass over the coarse bins per run)."""
    u, _, n, ok, s = _solve(proj, u0, tg, config, config.coarse_ftol)
    return u, proj.cost(u, tg), n, ok, s


#: The full-set runs (the polish, the E2 refinements) also stop where the quadratic model predicts at most this
#: fraction of the cost left to gain (docs/fitting.md, "Termination"); the coarse runs keep the ftol/xtol rule
#: alone, so the polish starts where it did before the rule.
FULL_SET_DTOL = 1e-9

#: Löw E2 starts of the E2 stage's own besides the Ngan optimum (docs/fitting.md, "Löw E2 stage"): the best
#: points of the start grid ranked by E2 (local minima first), each refined on the coarse set beside the Ngan one.
E2_STARTS = 2


def _restart_at_upper(proj, space, u, n, conv, tg: Target, config: FitConfig):
    """The model's `FitSpace.restart_at_upper` after the polish: where `param` ended at its upper bound (box
    coordinate within `brdffit.fit.space.AT_BOUND_TOL` of 1), LM on the same set from u with `params` at their
    start values (`brdffit.fit.space.start_coordinate`); the lower cost of the two is kept (so the fit's cost
    never rises), its steps added. Elsewhere u is returned unchanged."""
    name, reset = space.restart_at_upper
    coords = fs.coordinates(space)
    at = jnp.asarray([i for i, (p, _) in enumerate(coords) if p.name == name])
    idx = jnp.asarray([i for i, (p, _) in enumerate(coords) if p.name in reset])
    u_reset = jnp.asarray([fs.start_coordinate(space, p) for p, _ in coords if p.name in reset], u.dtype)

    def again(_):
        u2, _, n2, conv2, _ = _solve(proj, u.at[idx].set(u_reset), tg, config, dtol=FULL_SET_DTOL)
        take = proj.cost(u2, tg) < proj.cost(u, tg)  # both by one formula, so a tie is decided alike
        return jnp.where(take, u2, u), n + n2, jnp.where(take, conv2, conv)

    return jax.lax.cond(jnp.any(u[at] >= 1.0 - fs.AT_BOUND_TOL), again, lambda _: (u, n, conv), None)


def _fit_e2(proj, space, grid, u, params, tg_c: Target, data_c, data_f, mset_c, mset_f, config: FitConfig,
            n_channels: int = 3):
    """Löw's E2 fit after the Ngan fit (brdffit.fit.log_residual); returns (params, steps, converged).

    The refinement from the Ngan optimum (u, params) on the full set is always made. E2 has minima the Ngan
    optimum does not lead to (for metals: η near 2 where the Ngan optimum sits at η's bound), so the start grid is
    also ranked by E2 on the grid bins (each point with its Ngan-projected albedos) and its best `E2_STARTS`
    points (local minima first) and the Ngan optimum are refined on the coarse set. Only where one of those ends
    lower than the Ngan optimum's there is a second full-set refinement, from it; the lower E2 of the two is
    kept (so the result is never above the refinement from the Ngan optimum alone). `tg_c` is the Ngan stage's
    coarse target (for the grid points' albedos). `n_channels=1` for a channel fit's equal channels (the
    one-channel E2 problem of brdffit.fit.log_residual: the same iterates for a third of the work)."""
    lp = LogProblem(proj, albedo_names(proj.model), n_channels)
    lt_c, lt_f = log_target(mset_c, data_c, n_channels), log_target(mset_f, data_f, n_channels)
    z_ngan = lp.start(u, params)

    def refine(z0, lt, ftol, dtol=None):
        return refine_e2(lp, z0, lt, ftol, config.xtol, config.max_steps, dtol)

    def cost(z, lt):
        return jnp.sum(lp.residual(z, lt) ** 2)

    z1, n1, ok1 = refine(z_ngan, lt_f, config.ftol, FULL_SET_DTOL)
    if grid.shape[1] == 0 or E2_STARTS == 0:
        return lp.params(z1), n1, ok1
    g = jnp.asarray(grid)
    tg_g = every_kth_bin(tg_c, space.grid_bins)
    lt_g = every_kth_log_bin(lt_c, space.grid_bins)
    with coarse_tables(GRID_TABLE_DIVISOR):
        zs = jax.lax.map(lambda u0: lp.start(u0, named_params(proj, u0, tg_g)), g)
        costs = jax.lax.map(lambda z: cost(z, lt_g), zs)
    costs = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
    starts = zs[fs.start_order(costs, fs.grid_dims(space))[: min(E2_STARTS, g.shape[0])]]
    starts = jnp.concatenate([z_ngan[None], starts])
    with coarse_tables(COARSE_TABLE_DIVISOR):
        zc, nc, _ = jax.lax.map(lambda z0: refine(z0, lt_c, config.coarse_ftol), starts)
        cc = jax.lax.map(lambda z: cost(z, lt_c), zc)
    cc = jnp.where(jnp.isfinite(cc), cc, jnp.inf)
    best = jnp.argmin(cc)

    def from_other(_):
        z2, n2, ok2 = refine(zc[best], lt_f, config.ftol, FULL_SET_DTOL)
        take = cost(z2, lt_f) < cost(z1, lt_f)
        return jnp.where(take, z2, z1), n1 + n2, jnp.where(take, ok2, ok1)

    z, n, ok = jax.lax.cond(best > 0, from_other, lambda _: (z1, n1, ok1), None)
    return lp.params(z), n + jnp.sum(nc), ok


def _one_fitter(model: Model, config: FitConfig, e2_channels: int = 3):
    """fit(data_c (Nc,3), data_f (N,3), mset_c, mset_f, u_ngan=None) -> (u, steps, converged, params) of one
    material: the start grid, LM from its best points on the coarse set, the polish on the full set
    (docs/fitting.md). With `u_ngan` (the box coordinates of this config's Ngan fit, made earlier) the Ngan stage
    is that point and only Löw's E2 stage runs (`metric="low-e2"`); `e2_channels` as `_fit_e2`'s `n_channels`."""
    space = fs.fit_space(model)
    grid = start_grid(space, config)
    n_starts = space.n_starts if config.n_starts is None else config.n_starts
    d = grid.shape[1]

    def one(data_c, data_f, mset_c, mset_f, u_ngan=None):
        proj = projection(model)
        tg_c, tg_f = target(mset_c, data_c), target(mset_f, data_f)
        if u_ngan is not None:
            u, n, conv = u_ngan, jnp.asarray(0), jnp.asarray(True)
        elif d == 0:
            u, n, conv = jnp.zeros((0,)), jnp.asarray(0), jnp.asarray(True)
        else:
            g = jnp.asarray(grid)
            tg_g = every_kth_bin(tg_c, space.grid_bins)
            with coarse_tables(GRID_TABLE_DIVISOR):  # tabulated Λ (EPD, Student-t): the grid only ranks starts
                costs = jax.lax.map(lambda u: proj.cost(u, tg_g), g)
            costs = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
            starts = g[fs.start_order(costs, fs.grid_dims(space))[: min(n_starts, g.shape[0])]]
            # lax.map, not vmap: a batched while_loop runs every start for the longest one's steps
            with coarse_tables(COARSE_TABLE_DIVISOR):  # the coarse LM runs only seed the polish
                us, cs, steps, ok, ss = jax.lax.map(lambda u0: _coarse_run(proj, u0, tg_c, config), starts)
            cs = jnp.where(jnp.isfinite(cs), cs, jnp.inf)
            best = jnp.argmin(cs)
            u, n, conv = us[best], steps[best], ok[best]
            if config.polish:  # seeded with the coarse set's S (both sets' costs are normalised alike)
                u2, cost2, n2, conv2, _ = _solve(proj, u, tg_f, config, s_init=ss[best], dtol=FULL_SET_DTOL)
                take = jnp.isfinite(cost2)
                u = jnp.where(take, u2, u)
                n = n + n2
                conv = jnp.where(take, conv2, False)
                if space.restart_at_upper:
                    u, n, conv = _restart_at_upper(proj, space, u, n, conv, tg_f, config)
        params = named_params(proj, u, tg_f)
        if config.metric == "low-e2":
            params, n2, conv = _fit_e2(proj, space, grid, u, params, tg_c, data_c, data_f, mset_c, mset_f, config,
                                       e2_channels)
            n = n + n2
        return u, n, conv, params

    return one


def _separable_fitter(model: Model, config: FitConfig):
    """The same signature as `_one_fitter` for a channel-separable model (`FitSpace.separable`): the three
    channels fitted apart with the model's channel model (brdffit.fit.channels), then assembled."""
    fit_channel = _one_fitter(channels.channel_model(model), config, e2_channels=1)

    def one(data_c, data_f, mset_c, mset_f, u_ngan=None):
        # with u_ngan: the channels' coordinates of the joint u (param-major, channel-minor; `channels.assemble`)
        u_per = None if u_ngan is None else jnp.reshape(u_ngan, (-1, 3)).T
        per = (channels.split_channels(data_c), channels.split_channels(data_f), u_per)
        us, ns, convs, ps = jax.lax.map(lambda d: fit_channel(d[0], d[1], mset_c, mset_f, d[2]), per)
        u, params = channels.assemble(us, ps)
        return u, jnp.sum(ns), jnp.all(convs), params

    return one


@functools.lru_cache(maxsize=64)
def _batch_fitter(model_name: str, config: FitConfig):
    """The jitted batch fit of one model, compiled once per (model, config, data shapes, with or without u_ngan).

    Signature: (data_c (M,Nc,3), data_f (M,N,3), mset_c, mset_f, u_ngan (M, n) or None) -> (u, steps, converged,
    params, (Ngan error, E2)); `u_ngan`: the Ngan fits the E2 stage starts from (None: fit them).
    The measurement sets are arguments, not closed-over constants, so they are not baked into the program.
    """
    model = get_model(model_name)
    space = fs.fit_space(model)
    fit_one = _separable_fitter(model, config) if space.separable else _one_fitter(model, config)

    def one(data_c, data_f, mset_c, mset_f, u_ngan=None):
        u, n, conv, params = fit_one(data_c, data_f, mset_c, mset_f, u_ngan)
        # the table's number: recomputed from the final params through the model's own eval (not the residual)
        # and Löw's E2 on the same set and values, so that a report needs no second pass over the fits
        values = model.eval(model.params_from(params), mset_f.wi, mset_f.wo)
        error = metrics.ngan_error(values, data_f, mset_f)
        return u, n, conv, params, (error, metrics.low_e2(values, data_f, mset_f))

    def batch(data_c, data_f, mset_c, mset_f, u_ngan):
        if len(jax.devices()) > 1:  # vmap, so the sharded material axis is partitioned across devices
            return jax.vmap(one, in_axes=(0, 0, None, None, 0))(data_c, data_f, mset_c, mset_f, u_ngan)
        return jax.lax.map(lambda d: one(d[0], d[1], mset_c, mset_f, d[2]), (data_c, data_f, u_ngan))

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
    ngan_params: Sequence[dict] | None = None,
) -> list[dict]:
    """Fit one model to a batch of materials given their values on the coarse and full sets.

    data_coarse (M, Nc, 3), data_full (M, N, 3): NaN marks invalid bins. Returns one dict per material with
    `params` (plain floats / RGB lists), `error` (Ngan error), `e2` (Löw E2, both on the full set),
    `iterations`, `converged`, `at_bound`, `notes`. `ngan_params` (with `metric="low-e2"`): per material the
    params of the Ngan fit made earlier with this config's Ngan objective, which the E2 stage then starts from
    instead of fitting it again (docs/fitting.md, "Löw E2 stage"); their `iterations` are the E2 stage's.
    """
    require_x64("the fitter (brdffit.fit.fit_arrays)")
    model = get_model(model_name)
    if not model.fittable:
        raise FitError(f"model {model_name!r} has no fit space (neither linear albedos nor a declared `space`): "
                       "it can be evaluated, rendered and exported, not fitted")
    data_coarse = np.asarray(data_coarse, dtype=np.float64)
    data_full = np.asarray(data_full, dtype=np.float64)
    m = data_full.shape[0]
    for i in range(m):
        if not np.any(np.asarray(metrics.valid_mask(data_full[i]))):
            raise FitError(f"material #{i}: every bin of the data is invalid (negative or non-finite)")
    fitter, space = _batch_fitter(model_name, config)
    dc = _device_put_batch(_pad_batch(data_coarse, m))
    dfull = _device_put_batch(_pad_batch(data_full, m))
    u_ngan = None
    if ngan_params is not None:
        if config.metric != "low-e2" or len(ngan_params) != m:
            raise FitError("ngan_params: one Ngan fit per material, for a fit with metric 'low-e2'")
        u0 = [fs.coordinates_of(space, p) for p in ngan_params]
        if any(x is None for x in u0):
            raise FitError(f"model {model_name!r}: a Ngan fit's params do not map to its box coordinates")
        u_ngan = _device_put_batch(_pad_batch(np.stack(u0), m))
    u, steps, conv, params, (errors, e2s) = jax.block_until_ready(fitter(dc, dfull, mset_coarse, mset_full, u_ngan))
    u, steps, conv, errors, e2s = (np.asarray(a)[:m] for a in (u, steps, conv, errors, e2s))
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
        at_bound = fs.at_bound(space, u[i])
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
                "e2": float(e2s[i]),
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
    enable_x64()
    mset_c, mset_f = config_sets(config)
    data_c = np.stack([np.asarray(mat.sample(mset_c)) for mat in materials])
    data_f = np.stack([np.asarray(mat.sample(mset_f)) for mat in materials])
    return data_c, data_f


def fit_sampled(materials: Sequence, data_c, data_f, model_name: str, config: FitConfig = FitConfig(),
                ngan_params: Sequence[dict] | None = None):
    """Fit `model_name` to materials already sampled by `sample_materials`; returns FitResults (`ngan_params`:
    as for `fit_arrays`)."""
    enable_x64()
    mset_c, mset_f = config_sets(config)
    t0 = time.perf_counter()
    rows = fit_arrays(model_name, data_c, data_f, mset_c, mset_f, config, ngan_params)
    seconds = (time.perf_counter() - t0) / len(materials)
    return [
        FitResult(material=mat.name, model=model_name, seconds=seconds, source=mat.source, **row)
        for mat, row in zip(materials, rows, strict=True)
    ]


def fit_materials(materials: Sequence, model_name: str, config: FitConfig = FitConfig()) -> list[FitResult]:
    """Fit `model_name` to `materials` (brdffit.data.material.Material) as one batch; returns FitResults. The
    batch is fitted on the 4-D sets when the model or one of the materials is anisotropic (`pair_config`)."""
    for mat in materials:
        config = pair_config(config, model_name, mat)
    data_c, data_f = sample_materials(materials, config)
    return fit_sampled(materials, data_c, data_f, model_name, config)


def fit_material(material, model_name: str, config: FitConfig = FitConfig()) -> FitResult:
    """Fit one model to one material."""
    return fit_materials([material], model_name, config)[0]
