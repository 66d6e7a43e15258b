"""Löw's E2 objective from moments (brdffit.fit.log_residual) against the explicit log residual it replaces."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from brdffit import metrics
from brdffit.data.synthetic import evaluator
from brdffit.fit import albedo_names, projection
from brdffit.fit.channels import channel_model
from brdffit.fit.log_residual import LogProblem, log_target
from brdffit.fit.varpro import target
from brdffit.measure import measurement_set
from brdffit.models import get_model

SET = measurement_set((2, 6, 12))  # 12k bins: small enough for a dense Jacobian


def _data():
    """Data outside every model's family (a synthetic two-lobe plastic) with some invalid bins."""
    data = np.asarray(evaluator("two-lobe-plastic")(SET.wi, SET.wo)).copy()
    rng = np.random.default_rng(3)
    data[rng.random(SET.size) < 0.05, 1] = np.nan
    return data


def _problem(model):
    proj = projection(model)
    lp = LogProblem(proj, albedo_names(model))
    rng = np.random.default_rng(7)
    u = jnp.asarray(rng.uniform(0.2, 0.6, proj.p))
    params = {nm: jnp.asarray(rng.uniform(0.05, 0.5, 3)) for nm in albedo_names(model)}
    return lp, lp.start(u, params)


# mitsuba-roughconductor: a per-channel lobe (RGB η, k; batched tangents, as He's and SGD's), the cheapest one. SGD
# itself is fitted only through its one-channel model (sgd[channel]), never as a whole by LogProblem.
MODELS = ["ggx", "low-smooth", "mitsuba-roughconductor", "gltf-pbr"]


@pytest.mark.parametrize("model_name", MODELS + ["sgd[channel]"])
def test_normal_equations_match_the_explicit_jacobian(model_name):
    """‖r‖², JᵀJ and Jᵀr from the per-channel moments equal those of the dense Jacobian of the explicit residual
    (plain lobes, per-channel lobes with batched tangents, a separable model's channel model, a model with no
    albedos), and ‖r‖² is E2² of the params at z."""
    model = channel_model(get_model("sgd")) if model_name == "sgd[channel]" else get_model(model_name)
    lp, z = _problem(model)
    data = _data()
    tg = log_target(SET, jnp.asarray(data))
    # jitted: run eagerly, every op is dispatched and compiled on its own (ggx: 13.9 s in CI before, 3.9 s after)
    cost, jtj, jtr = jax.jit(lp.normal_equations)(z, tg)
    r = jax.jit(lp.residual)(z, tg)
    jac = jax.jit(jax.jacfwd(lp.residual))(z, tg)
    np.testing.assert_allclose(float(cost), float(r @ r), rtol=1e-12)
    scale = np.max(np.abs(np.asarray(jac.T @ jac)))
    np.testing.assert_allclose(np.asarray(jtj), np.asarray(jac.T @ jac), rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(np.asarray(jtr), np.asarray(jac.T @ r), rtol=1e-9, atol=1e-12 * np.max(np.abs(jtr)))
    f = model.eval(model.params_from(lp.params(z)), SET.wi, SET.wo)
    np.testing.assert_allclose(float(cost), float(metrics.low_e2(f, jnp.asarray(data), SET)) ** 2, rtol=1e-10)


def test_start_keeps_the_albedos():
    """z = (u, √albedo): the params at the start are the shape at u and the given albedos."""
    model = get_model("ggx")
    lp, z = _problem(model)
    tg = target(SET, jnp.asarray(_data()))
    del tg
    params = lp.params(z)
    back = lp.start(z[: lp.p], params)
    np.testing.assert_allclose(np.asarray(back), np.asarray(z), rtol=1e-14)
