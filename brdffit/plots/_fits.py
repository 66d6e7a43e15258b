"""Fits as the figures take them: (model or name, params) pairs, results.jsonl records or FitResults."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.errors import BrdffitError


def as_fit(fit):
    """(Model, params dict of arrays) from a (model or name, params) pair, a results.jsonl record (dict with
    'model' and 'params') or an object with .model/.params (brdffit.fit.FitResult)."""
    return as_fit_labelled(fit)[:2]


def as_fit_labelled(fit):
    """(Model, params, label): the label is the model name, with the record's Ngan error when it has one."""
    from brdffit.models import Model, get_model

    error = None
    if isinstance(fit, dict):
        if "model" not in fit or "params" not in fit:
            raise BrdffitError("a fit record needs the keys 'model' and 'params' (a results.jsonl line)")
        model, params, error = fit["model"], fit["params"], fit.get("error")
    elif hasattr(fit, "model") and hasattr(fit, "params"):
        model, params, error = fit.model, fit.params, getattr(fit, "error", None)
    else:
        model, params = fit
    if not isinstance(model, Model):
        model = get_model(str(model))
    full = model.params_from({k: v for k, v in params.items() if k in model.param_names})
    label = model.name if error is None else f"{model.name} (Ngan E = {float(error):.4g})"
    return model, full, label


def labelled_fits(fits):
    out = [as_fit_labelled(f) for f in fits]
    seen: dict[str, int] = {}
    for i, (m, p, label) in enumerate(out):
        seen[label] = seen.get(label, 0) + 1
        if seen[label] > 1:
            out[i] = (m, p, f"{label} [{seen[label]}]")
    return out


@functools.cache
def _compiled_eval(model):
    """jax.jit of model.eval, one per model: the params are arguments, so every fit of a model shares the
    compiled program (eager evaluation of e.g. He's series costs ~1 s per call in dispatch and compilation)."""
    return jax.jit(model.eval)


def eval_fit(model, params, wi, wo):
    """f (..., 3) of a fit at directions wi, wo (float64 NumPy)."""
    return np.asarray(_compiled_eval(model)(params, jnp.asarray(wi), jnp.asarray(wo)), dtype=np.float64)


def material_values(material, wi, wo):
    """The data's f (..., 3) at directions in the material's tangent frame (`Material.in_tangent_frame`: x along
    the tangent of a rotated anisotropic target, the frame the fitted models are written in), else its
    `evaluate`; float64 NumPy."""
    fn = getattr(material, "in_tangent_frame", None) or material.evaluate
    return np.asarray(fn(jnp.asarray(wi), jnp.asarray(wo)), dtype=np.float64)


def material_name(material) -> str:
    return getattr(material, "name", str(material))
