"""What every export format shares: the `Exported` material, the deviation measure, and the errors.

A format module (`brdffit.export.mitsuba`, `mtlx`, `gltf`, `merl`) provides
- `EXTENSION`: the file suffix;
- `express(model, params) -> Exported`: the target material for a fitted (model, params), or
  `CannotExpress` when the format has no form for that model;
- `write(path, exported, name)`: the file.

`Exported.evaluate(wi, wo)` is the exported material's BRDF *as the target renderer defines it* (a
transcription of the renderer's definition, tested against the renderer where one is importable), so that
`max_rel_dev` (docs/export.md) states how far the file is from our model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.errors import BrdffitError

EXACT_TOLERANCE = 1e-3  # `exact` iff max_rel_dev ≤ this (docs/export.md)


class ExportError(BrdffitError):
    """An export that cannot be carried out (no matching fit, unknown format, ...): one line."""


class CannotExpress(ExportError):
    """The format has no form for this model (or these params)."""


@dataclass(frozen=True)
class Exported:
    """A material in a target format: `spec` (what the writer writes) and `evaluate` (its BRDF there)."""

    spec: dict
    evaluate: Callable  # (wi (..., 3), wo (..., 3)) -> f (..., 3) in 1/sr, as the target defines it
    notes: tuple[str, ...] = field(default_factory=tuple)  # which terms are approximated, for export.json


def rgb(x) -> list[float]:
    """Three plain floats (an RGB param, or a scalar broadcast)."""
    return [float(v) for v in np.broadcast_to(np.asarray(x, np.float64), (3,))]


def rel_dev(f_target, f_ours):
    """Per direction: max_c |f_target,c − f_ours,c| / max_c f_ours,c (docs/export.md); 0 where both are 0,
    inf where ours is 0 and the target is not."""
    num = jnp.max(jnp.abs(f_target - f_ours), axis=-1)
    den = jnp.max(f_ours, axis=-1)
    return jnp.where(num == 0, 0.0, num / jnp.where(den > 0, den, 0.0))


def max_rel_dev(target_eval, model, params, mset, chunk: int = 1 << 18, with_argmax: bool = False):
    """max over the measurement set's directions of `rel_dev` between the target and our model (float), and
    with `with_argmax` also the index of the worst direction."""
    p = model.params_from(params)

    @jax.jit
    def dev(wi, wo):
        return rel_dev(target_eval(wi, wo), model.eval(p, wi, wo))

    n = mset.wi.shape[0]
    parts = []
    for s in range(0, n, chunk):
        a, b = mset.wi[s : s + chunk], mset.wo[s : s + chunk]
        k = a.shape[0]
        if k < chunk and s > 0:  # pad the last chunk: one compilation
            a = jnp.pad(a, ((0, chunk - k), (0, 0)), mode="edge")
            b = jnp.pad(b, ((0, chunk - k), (0, 0)), mode="edge")
        parts.append(np.asarray(dev(a, b))[:k])
    d = np.concatenate(parts)
    d = np.where(np.isnan(d), np.inf, d)
    i = int(np.argmax(d))
    return (float(d[i]), i) if with_argmax else float(d[i])
