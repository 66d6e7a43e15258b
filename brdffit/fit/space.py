"""The fitter's coordinates for a model's `FitSpace` (docs/fitting.md, "Box coordinates" and "Starts").

Each fit parameter lives in [lo, hi] as a function of a box coordinate u ∈ [0, 1]: θ = lo + (hi − lo)·u, or
log θ = log lo + (log hi − log lo)·u for wide positive ranges. An RGB fit parameter is three coordinates, one
per channel. Starts come from a product grid over the fit parameters (an RGB parameter takes one grid value
for its three channels), scored by the projected cost; LM then frees every coordinate.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from brdffit.models import LinearModel, Param
from brdffit.models.space import FitSpace


def fit_space(model: LinearModel) -> FitSpace:
    """The model's fit space (its own `space`, or its shape params iterated directly)."""
    return model.fit_space()


def coordinates(space: FitSpace) -> list[tuple[Param, int | None]]:
    """The box coordinates in order: (param, channel) for each channel of an RGB param, (param, None) else."""
    out: list[tuple[Param, int | None]] = []
    for p in space.params:
        out += [(p, c) for c in range(3)] if p.rgb else [(p, None)]
    return out


def n_coordinates(space: FitSpace) -> int:
    return len(coordinates(space))


def step_work(model) -> float:
    """The work of one LM step of a model's fit relative to a closed-form lobe with one coordinate: its lobe's
    cost per bin (`Model.eval_cost`) times (coordinates + 1), the value and one tangent per coordinate. The
    report polishes the costliest models on a subset (brdffit.report.build.model_configs) and the recovery tests
    fit them on sparser sets by this measure."""
    return model.eval_cost * (n_coordinates(fit_space(model)) + 1)


def coordinate_names(space: FitSpace) -> list[str]:
    """'alpha' for a scalar coordinate, 'alpha[r]' / '[g]' / '[b]' for the channels of an RGB one."""
    return [p.name if c is None else f"{p.name}[{'rgb'[c]}]" for p, c in coordinates(space)]


def _is_log(p: Param) -> bool:
    return p.lower > 0 and p.upper / p.lower > 50.0


def to_param(p: Param, u):
    """The param at box coordinate u ∈ [0, 1]: lo + (hi − lo) u, or log-linear for wide positive ranges.

    The solver keeps u in [0, 1] by projection (`brdffit.fit.solver.BoxDescent`), so a param whose optimum
    lies on a bound stops exactly there; a smooth unconstrained transform (sigmoid, sine) instead makes
    Gauss–Newton chase the bound for hundreds of steps, because JᵀJ vanishes there while the true curvature
    does not."""
    u = jnp.clip(u, 0.0, 1.0)
    if _is_log(p):
        return jnp.exp(math.log(p.lower) + (math.log(p.upper) - math.log(p.lower)) * u)
    return p.lower + (p.upper - p.lower) * u


def from_param(p: Param, value: float) -> float:
    """The box coordinate of a param value (the inverse of `to_param`), clipped to [0, 1]."""
    if _is_log(p):
        u = (math.log(value) - math.log(p.lower)) / (math.log(p.upper) - math.log(p.lower))
    else:
        u = (value - p.lower) / (p.upper - p.lower)
    return min(max(u, 0.0), 1.0)


def space_shape(space: FitSpace, u) -> dict:
    """The model's shape params at box coordinates u (n_coordinates,)."""
    values, i = {}, 0
    for p in space.params:
        if p.rgb:
            values[p.name] = to_param(p, u[i : i + 3])
            i += 3
        else:
            values[p.name] = to_param(p, u[i])
            i += 1
    return space.to_shape(values)


def start_coordinate(space: FitSpace, p: Param) -> float:
    """The box coordinate where a fit param starts when the start grid does not span it: its
    `space.start_values` entry, else its `Param` default."""
    return from_param(p, dict(space.start_values).get(p.name, p.default))


def coordinates_of(space: FitSpace, params: dict) -> np.ndarray | None:
    """The box coordinates of a fit's params (the inverse of `space_shape`), or None where the space's coordinates
    are not the model's params (a reparametrisation such as Lafortune's ψ) or do not give them back to 1e-12."""
    u = []
    for p, c in coordinates(space):
        if p.name not in params:
            return None
        v = np.asarray(params[p.name], dtype=np.float64)
        u.append(from_param(p, float(v[c] if c is not None else v)))
    u = np.asarray(u)
    back = space_shape(space, jnp.asarray(u))
    for name, v in back.items():
        if name not in params or not np.allclose(np.asarray(v), np.asarray(params[name]), rtol=1e-12, atol=1e-300):
            return None
    return u


def _tie_matrix(space: FitSpace) -> np.ndarray:
    """(n_coordinates, n_params) 0/1: the coordinates of each fit param (an RGB param's three share one)."""
    coords = coordinates(space)
    out = np.zeros((len(coords), len(space.params)))
    for row, (p, _) in enumerate(coords):
        out[row, space.params.index(p)] = 1.0
    return out


def grid_dims(space: FitSpace) -> int:
    """The number of fit params the start grid spans (`FitSpace.grid_params`, default all)."""
    return len(space.grid_params) if space.grid_params else len(space.params)


def grid(space: FitSpace, total: int) -> np.ndarray:
    """A product grid of starts over the fit params (about `total` points when there are two), spread evenly
    in each box axis, in box coordinates (n, n_coordinates): an RGB param's channels share each grid value.
    With `space.grid_params` the grid spans those params and the others sit at their `space.start_values`
    (else their `Param` default)."""
    if not space.params:
        return np.zeros((1, 0))
    spanned = [p for p in space.params if not space.grid_params or p.name in space.grid_params]
    d = len(spanned)
    # `total` per axis pair: 48 points for one param, ~10 per axis for two, 6 per axis for three
    per = max(3, int(round((total * 2 ** (d - 1)) ** (1.0 / d))))
    axes = [np.linspace(0.02, 0.98, per) for _ in range(d)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    tied = np.empty((points.shape[0], len(space.params)))
    for j, p in enumerate(space.params):
        tied[:, j] = points[:, spanned.index(p)] if p in spanned else start_coordinate(space, p)
    return tied @ _tie_matrix(space).T


def start_order(costs, d: int):
    """Grid indices in the order LM starts are taken: the grid's local minima (no better neighbour along
    any of the d grid axes, i.e. one point per basin the grid resolves) by cost, then every other point by cost.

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


#: a box coordinate within this of 0 or 1 has ended at its bound (`at_bound`, the engine's `restart_at_upper`)
AT_BOUND_TOL = 1e-6


def at_bound(space: FitSpace, u, tol: float = AT_BOUND_TOL) -> list[str]:
    """The model params set by a coordinate that ended within `tol` of its box bound (in the model's terms:
    Lafortune's ψ at a bound reports cxy, cz)."""
    out: list[str] = []
    for (p, _), x in zip(coordinates(space), np.asarray(u), strict=True):
        if x < tol or x > 1 - tol:
            out += [n for n in space.model_params_of(p.name) if n not in out]
    return out
