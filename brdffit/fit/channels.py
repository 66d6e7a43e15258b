"""Channel-separable fits: a model whose shape params are all RGB, channel c of the lobe depending only on
channel c of each (`FitSpace.separable`, e.g. Bagher et al. 2012's SGD), is three independent one-channel
problems (docs/fitting.md, "Separable channels").

The Ngan error is E² = Σ_c E_c² / 3 with E_c the error of channel c alone, and channel c's residual depends only on
its own shape params and albedos. So the fitter solves each channel apart with the model's *channel model*: the
same lobe with scalar shape params, fitted to the data's channel c copied into all three channels (whose Ngan
error is E_c). Per LM step that is a third of the tangents per bin of the joint 3·p-coordinate problem and a
block-diagonal Gauss–Newton matrix solved as three small ones; the optimum is the same, since the problems are
independent. `assemble` puts the three solutions back into the model's RGB params.
"""

from __future__ import annotations

import dataclasses
import functools

import jax.numpy as jnp

from brdffit.models import LinearModel
from brdffit.models.base import linear_model


@functools.cache
def channel_model(model: LinearModel) -> LinearModel:
    """The one-channel model of a separable model: scalar copies of its shape params, the lobe evaluated with
    them as 1-channel arrays and broadcast to (..., 3) (equal channels, `rgb_lobe=False`), the space's start
    strategy and identifiable ranges kept."""
    space = model.fit_space()
    if not space.separable or not all(p.rgb for p in space.params):
        raise ValueError(f"model {model.name!r}: not channel-separable (FitSpace.separable with RGB shape params)")
    scalar = tuple(dataclasses.replace(p, rgb=False) for p in space.params)
    names = {p.name for p in scalar}
    lobe_fn = model.lobe_fn

    def lobe(p, wi, wo):
        one = {k: (jnp.reshape(v, (1,)) if k in names else v) for k, v in p.items()}
        v = lobe_fn(one, wi, wo)
        return jnp.broadcast_to(v, v.shape[:-1] + (3,))

    by_name = {p.name: p for p in scalar}
    shape_params = tuple(by_name.get(p.name, p) for p in model.shape_params)
    return linear_model(f"{model.name}[channel]", shape_params, lobe, model.summary,
                        lobe_albedos=model.lobe_albedos, diffuse=model.diffuse, eval_cost=model.eval_cost,
                        space=dataclasses.replace(space, params=scalar, separable=False))


def split_channels(data):
    """(N, 3) data -> (3, N, 3): channel c's values copied into all three channels, per c."""
    return jnp.stack([jnp.broadcast_to(data[:, c : c + 1], data.shape) for c in range(3)])


def assemble(us, params: dict) -> tuple[jnp.ndarray, dict]:
    """The model's box coordinates and params from the three channel fits: `us` (3, p) and `params` (each
    value (3,) for a shape param, (3, 3) for an albedo: channel fit × its equal channels). Coordinates follow
    `brdffit.fit.space.coordinates` (param-major, channel-minor)."""
    u = jnp.transpose(us).reshape(-1)
    out = {name: v if v.ndim == 1 else jnp.diagonal(v) for name, v in params.items()}  # albedo: channel c of fit c
    return u, out
