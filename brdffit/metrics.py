"""Error metrics between model values and data values on a measurement set (docs/metric.md).

Every metric takes f_model (N, 3), f_data (N, 3) in 1/sr (not multiplied by cos θi) and the `MeasurementSet`
they were sampled on, and returns a float64 scalar (a JAX array; all metrics are jit- and grad-traceable).
A data bin is used only when all three channels are finite and ≥ 0 (`valid_mask`); other bins (MERL's
negative "unmeasured" marks, NaN) are dropped, not propagated. With no valid bin at all a metric is NaN —
callers check (`jnp.isnan`) and report it. A non-finite model value in a valid bin does make the metric NaN.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


@jax.jit
def valid_mask(f_data):
    """(N,) bool: the bins whose data value is finite and ≥ 0 in every channel."""
    f_data = jnp.asarray(f_data)
    return jnp.all(jnp.isfinite(f_data) & (f_data >= 0), axis=-1)


def _prepare(f_model, f_data, mset):
    f_model, f_data = jnp.asarray(f_model), jnp.asarray(f_data)
    ok = valid_mask(f_data)
    data = jnp.where(ok[:, None], f_data, 0.0)  # no NaN reaches the arithmetic (nor its gradient)
    model = jnp.where(ok[:, None], f_model, 0.0)
    w = jnp.where(ok, mset.weight, 0.0)
    return model, data, w, mset.cos_i[:, None]


@jax.jit
def ngan_error(f_model, f_data, mset):
    """Ngan et al. 2005 error, exactly docs/metric.md:
    E = sqrt( Σ_b w_b Σ_c [cos θi,b (f_model,c(b) − f_data,c(b))]² / (3 Σ_b w_b) ) over valid bins b."""
    model, data, w, c = _prepare(f_model, f_data, mset)
    sq = jnp.sum((c * (model - data)) ** 2, axis=-1)
    return jnp.sqrt(jnp.sum(w * sq) / (3.0 * jnp.sum(w)))


@jax.jit
def low_e2(f_model, f_data, mset):
    """Löw et al. 2012 E2 ("BRDF models for accurate and efficient rendering of glossy surfaces"): the
    weighted RMS over valid bins and channels of ln(1 + f_model cos θi) − ln(1 + f_data cos θi)."""
    model, data, w, c = _prepare(f_model, f_data, mset)
    d = jnp.log1p(c * model) - jnp.log1p(c * data)
    return jnp.sqrt(jnp.sum(w * jnp.sum(d**2, axis=-1)) / (3.0 * jnp.sum(w)))


@jax.jit
def relative_l2(f_model, f_data, mset):
    """Relative L2 error ‖cos θi (f_model − f_data)‖ / ‖cos θi f_data‖ with the measure weights, over valid
    bins and channels (the Ngan error divided by the weighted RMS of the cos-weighted data; dimensionless)."""
    model, data, w, c = _prepare(f_model, f_data, mset)
    num = jnp.sum(w * jnp.sum((c * (model - data)) ** 2, axis=-1))
    den = jnp.sum(w * jnp.sum((c * data) ** 2, axis=-1))
    return jnp.sqrt(num / den)


METRICS = {"ngan": ngan_error, "low-e2": low_e2, "relative-l2": relative_l2}
