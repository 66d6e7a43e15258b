"""Variable projection from moments (brdffit.fit.varpro) against the explicit long residual it replaces."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize

from brdffit import metrics
from brdffit.data.synthetic import evaluator
from brdffit.fit import named_params, projection
from brdffit.fit.varpro import target
from brdffit.measure import measurement_set
from brdffit.models import REGISTRY, LinearModel, get_model

SET = measurement_set((2, 6, 12))  # 12k bins: small enough for dense checks


def _data(seed=0):
    """Data outside every model's family (a synthetic two-lobe plastic) with some invalid bins."""
    data = np.asarray(evaluator("two-lobe-plastic")(SET.wi, SET.wo)).copy()
    rng = np.random.default_rng(seed)
    data[rng.random(SET.size) < 0.05, 0] = np.nan
    data[rng.random(SET.size) < 0.05, 2] = -1.0
    return data


def _u(proj, seed=1):
    """Box coordinates away from the ends, where every lobe is well above underflow (at Lafortune's or
    Phong's largest exponents a lobe is ~1e-50 and its albedo is not identifiable)."""
    return jnp.asarray(np.random.default_rng(seed).uniform(0.2, 0.6, proj.p))


@functools.cache
def _lobes(model_name):
    """The model's lobes at box coordinates u on SET, jitted once per model (eagerly, every op of a lobe is
    dispatched and compiled on its own: He's FD check below evaluates it 2p + 1 times)."""
    proj = projection(get_model(model_name))
    return jax.jit(lambda u: proj.lobes(proj.shape(u), SET.wi, SET.wo))


def _explicit(model_name, u, data):
    """Reference: the projected residual built densely — design matrix Φ (N·3 rows per channel), scipy NNLS
    per channel — and its cost; everything in numpy from the model's own lobe values."""
    valid = np.asarray(metrics.valid_mask(data))
    w = np.where(valid, np.asarray(SET.weight), 0.0)
    q = w * np.asarray(SET.cos_i) ** 2 / (3 * w.sum())
    d = np.where(valid[:, None], data, 0.0)
    s = np.sqrt(q / np.sum(q[:, None] * d**2))
    lobes = np.asarray(_lobes(model_name)(jnp.asarray(u)))  # (L, N, 3)
    r = []
    for c in range(3):
        phi = np.column_stack([np.full(SET.size, 1 / np.pi)] + [lob[:, c] for lob in lobes])
        x, _ = scipy.optimize.nnls(s[:, None] * phi, s * d[:, c])
        r.append(s * (phi @ x - d[:, c]))
    return np.concatenate(r)


FITTED = [m for m, model in REGISTRY.items() if isinstance(model, LinearModel) and model.fitted]


@pytest.mark.parametrize("model_name", FITTED)
def test_cost_and_albedos_match_a_dense_nnls(model_name):
    proj = projection(get_model(model_name))
    data = _data()
    tg = target(SET, data)
    u = _u(proj)
    r = _explicit(model_name, u, data)
    np.testing.assert_allclose(float(jax.jit(proj.cost)(u, tg)), r @ r, rtol=1e-9)
    np.testing.assert_allclose(np.asarray(jax.jit(proj.residual)(u, tg)), r, atol=1e-9 * np.abs(r).max())


@pytest.mark.parametrize("model_name", [m for m in FITTED if m != "lambert"])
def test_normal_equations_match_the_explicit_jacobian(model_name):
    """‖r‖², JᵀJ and Jᵀr from the moments equal those of the explicit residual with its Jacobian (forward
    mode through the NNLS), and central differences of the dense-NNLS residual confirm that Jacobian."""
    proj = projection(get_model(model_name))
    data = _data()
    tg = target(SET, data)
    u = _u(proj)
    # one program, not three: the residual, its Jacobian and the moments' normal equations
    together = jax.jit(lambda u, tg: (proj.residual(u, tg), jax.jacfwd(proj.residual)(u, tg),
                                      proj.normal_equations(u, tg)))
    r, jac, (cost, jtj, jtr) = together(u, tg)
    np.testing.assert_allclose(float(cost), float(r @ r), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(jtj), np.asarray(jac.T @ jac), rtol=1e-9, atol=1e-12 * float(jnp.max(jtj)))
    np.testing.assert_allclose(np.asarray(jtr), np.asarray(jac.T @ r), rtol=1e-8, atol=1e-11 * float(jnp.max(jtj)))
    h = 1e-6
    for i in range(proj.p):
        e = np.zeros(proj.p)
        e[i] = h
        fd = (_explicit(model_name, u + e, data) - _explicit(model_name, u - e, data)) / (2 * h)
        np.testing.assert_allclose(np.asarray(jac[:, i]), fd, atol=1e-5 * np.abs(fd).max() + 1e-12)


@pytest.mark.parametrize("model_name", ["ggx", "lafortune", "ggx2"])
def test_compressed_residual_has_the_same_gauss_newton_model(model_name):
    """‖J̃δ + r̃‖² = ‖Jδ + r‖² for every δ: J̃ᵀJ̃ = JᵀJ, J̃ᵀr̃ = Jᵀr, ‖r̃‖² = ‖r‖²."""
    proj = projection(get_model(model_name))
    tg = target(SET, _data())
    u = _u(proj)
    cost, jtj, jtr = jax.jit(proj.normal_equations)(u, tg)
    fn = proj.compressed_residual()
    rt = jax.jit(fn)(u, tg)
    jt = jax.jit(jax.jacfwd(fn))(u, tg)
    assert rt.shape == (proj.p + 1,)
    np.testing.assert_allclose(float(rt @ rt), float(cost), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(jt.T @ jt), np.asarray(jtj), rtol=1e-10, atol=1e-13 * float(jnp.max(jtj)))
    np.testing.assert_allclose(np.asarray(jt.T @ rt), np.asarray(jtr), rtol=1e-8, atol=1e-12 * float(jnp.max(jtj)))


def test_named_params_reproduce_the_cost():
    """The albedos the projection solves for, put into the model's own eval, give the projected cost."""
    model = get_model("ggx")
    proj = projection(model)
    data = _data()
    tg = target(SET, data)
    u = _u(proj)

    @jax.jit  # one program (eagerly, each op compiles apiece)
    def error_and_cost(u):
        err = metrics.ngan_error(model.eval(named_params(proj, u, tg), SET.wi, SET.wo), jnp.asarray(data), SET)
        return err, proj.cost(u, tg)

    err, cost = error_and_cost(u)
    rms = metrics.ngan_error(jnp.zeros_like(jnp.asarray(data)), jnp.asarray(data), SET)
    np.testing.assert_allclose(float((err / rms) ** 2), float(cost), rtol=1e-9)


@pytest.mark.parametrize("model_name", FITTED)
def test_channel_flag_matches_the_lobe(model_name):
    """A lobe not declared `rgb_lobe` is the same in all three channels (the moments share its products)."""
    model = get_model(model_name)
    if not model.has_lobe:
        return
    proj = projection(model)
    lobes = np.asarray(proj.lobes(proj.shape(_u(proj)), SET.wi, SET.wo))
    same = bool(np.all(lobes[..., 0] == lobes[..., 1]) and np.all(lobes[..., 0] == lobes[..., 2]))
    assert same != model.rgb_lobe, f"{model_name}: rgb_lobe={model.rgb_lobe} but channels equal={same}"
