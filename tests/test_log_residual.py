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
from brdffit.fit.log_residual import LogProblem, log_target, refine_e2
from brdffit.fit.varpro import target
from brdffit.geometry import half_vector
from brdffit.measure import measurement_set
from brdffit.models import get_model
from brdffit.models.base import linear_model
from brdffit.models.param import Param
from brdffit.models.space import FitSpace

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
    # jitted (run eagerly, every op is dispatched and compiled on its own: ggx 13.9 s in CI before, 3.9 s jitted),
    # and as one program rather than three (sgd[channel] 20.6 -> 19.4 s, the five cases 37 -> 30 s alone)
    def everything(z, tg):
        f = model.eval(model.params_from(lp.params(z)), SET.wi, SET.wo)
        return (lp.normal_equations(z, tg), lp.residual(z, tg), jax.jacfwd(lp.residual)(z, tg),
                metrics.low_e2(f, jnp.asarray(data), SET))

    (cost, jtj, jtr), r, jac, e2 = jax.jit(everything)(z, tg)
    np.testing.assert_allclose(float(cost), float(r @ r), rtol=1e-12)
    scale = np.max(np.abs(np.asarray(jac.T @ jac)))
    np.testing.assert_allclose(np.asarray(jtj), np.asarray(jac.T @ jac), rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(np.asarray(jtr), np.asarray(jac.T @ r), rtol=1e-9, atol=1e-12 * np.max(np.abs(jtr)))
    np.testing.assert_allclose(float(cost), float(e2) ** 2, rtol=1e-10)


def test_start_keeps_the_albedos():
    """z = (u, √albedo): the params at the start are the shape at u and the given albedos."""
    model = get_model("ggx")
    lp, z = _problem(model)
    tg = target(SET, jnp.asarray(_data()))
    del tg
    params = lp.params(z)
    back = lp.start(z[: lp.p], params)
    np.testing.assert_allclose(np.asarray(back), np.asarray(z), rtol=1e-14)


def _rgb_blinn():
    """A cheap channel-separable model (a Blinn-Phong lobe with a per-channel exponent): the one-channel tests'
    model (SGD's channel model is covered above; it costs ~30 s to compile)."""

    def lobe(p, wi, wo):
        h = half_vector(wi, wo)
        return (p["n"] + 2.0) / (2.0 * jnp.pi) * jnp.maximum(h[..., 2:3], 0.0) ** p["n"]

    n = Param("n", 1.0, 500.0, 20.0, rgb=True)
    return linear_model("rgb-blinn[test]", (n,), lobe, "test model", rgb_lobe=True,
                        space=FitSpace((n,), separable=True))


def _equal_channel_problem():
    """A separable model's channel model at a random point, data with three equal channels (a channel fit's), and
    the map P from the one-channel coordinates z′ = (u, y′) to the three-channel ones (u, y′/√3 in each
    channel)."""
    model = channel_model(_rgb_blinn())
    proj = projection(model)
    names = albedo_names(model)
    data = _data()
    data = np.repeat(data[:, 1:2], 3, axis=1)  # channel 1 (with its invalid bins) in all three
    rng = np.random.default_rng(11)
    u = jnp.asarray(rng.uniform(0.2, 0.6, proj.p))
    params = {nm: jnp.full(3, rng.uniform(0.05, 0.5)) for nm in names}
    lp1, lp3 = LogProblem(proj, names, channels=1), LogProblem(proj, names, channels=3)
    p, k = proj.p, len(names)
    pmat = np.zeros((lp3.n, lp1.n))
    pmat[np.arange(p), np.arange(p)] = 1.0
    for j in range(k):
        pmat[p + 3 * j : p + 3 * j + 3, p + j] = 1.0 / np.sqrt(3.0)
    return lp1, lp3, lp1.start(u, params), lp3.start(u, params), jnp.asarray(data), pmat


def test_one_channel_problem_is_the_equal_channel_restriction():
    """The one-channel E2 problem (module docstring): z′ maps to z by the isometry P, where ‖r‖² is the same,
    Jᵀr′ = PᵀJᵀr and J′ᵀJ′ = PᵀJᵀJP; its moments equal its explicit residual's dense Jacobian; the params agree."""
    lp1, lp3, z1, z3, data, pmat = _equal_channel_problem()
    np.testing.assert_allclose(np.asarray(z3), pmat @ np.asarray(z1), rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(np.asarray(z1)), np.linalg.norm(np.asarray(z3)), rtol=1e-14)
    t1, t3 = log_target(SET, data, channels=1), log_target(SET, data)
    c1, a1, g1 = jax.jit(lp1.normal_equations)(z1, t1)
    c3, a3, g3 = jax.jit(lp3.normal_equations)(z3, t3)
    np.testing.assert_allclose(float(c1), float(c3), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(g1), pmat.T @ np.asarray(g3), rtol=1e-9, atol=1e-13 * np.max(np.abs(g3)))
    np.testing.assert_allclose(np.asarray(a1), pmat.T @ np.asarray(a3) @ pmat, rtol=1e-9,
                               atol=1e-13 * np.max(np.abs(a3)))
    r = jax.jit(lp1.residual)(z1, t1)
    jac = jax.jit(jax.jacfwd(lp1.residual))(z1, t1)
    np.testing.assert_allclose(float(c1), float(r @ r), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(a1), np.asarray(jac.T @ jac), rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(np.asarray(jac.T @ jac))))
    np.testing.assert_allclose(np.asarray(g1), np.asarray(jac.T @ r), rtol=1e-9, atol=1e-12 * np.max(np.abs(g1)))
    for name, v in lp1.params(z1).items():
        np.testing.assert_allclose(np.asarray(v), np.asarray(lp3.params(z3)[name]), rtol=1e-14, err_msg=name)


def test_one_channel_refinement_takes_the_three_channel_steps():
    """LM on the one-channel problem ends where the three-channel one does (its iterates are the three-channel
    ones to rounding; near the optimum a step whose cost change is at the rounding floor may be accepted by one and
    rejected by the other, so the step counts may differ by a few)."""
    lp1, lp3, z1, z3, data, _ = _equal_channel_problem()
    t1, t3 = log_target(SET, data, channels=1), log_target(SET, data)
    (e1, n1, ok1), (e3, n3, ok3) = (
        jax.jit(lambda z, t, lp=lp: refine_e2(lp, z, t, 1e-10, 1e-10, 200))(z, t)
        for lp, z, t in ((lp1, z1, t1), (lp3, z3, t3))
    )
    assert bool(ok1) and bool(ok3)
    assert int(n1) > 5 and abs(int(n1) - int(n3)) <= 4
    assert np.linalg.norm(np.asarray(e1 - z1)) > 1e-3  # it moved
    for name, v in lp1.params(e1).items():
        np.testing.assert_allclose(np.asarray(v), np.asarray(lp3.params(e3)[name]), rtol=1e-10, err_msg=name)


def test_one_channel_needs_equal_channels():
    """A per-channel lobe (or a direct problem) has no one-channel E2 problem: a clear error."""
    model = get_model("mitsuba-roughconductor")
    with pytest.raises(ValueError, match="channels=1"):
        LogProblem(projection(model), albedo_names(model), channels=1)
