"""The fitter's Levenberg–Marquardt runs never return a point worse than their start
(brdffit.fit.solver.not_above_start, docs/fitting.md "Solver")."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from brdffit.fit.solver import not_above_start


def test_a_run_that_ended_above_its_start_returns_the_start():
    z0, z = jnp.asarray([0.1, 0.2]), jnp.asarray([0.3, 0.4])
    for cost, cost0, back in ((1.0, 2.0, False), (2.0, 2.0, False), (2.2e-3, 1.7e-4, True), (np.nan, 1.0, True),
                              (np.inf, 1.0, True)):
        out, c, worse = not_above_start(z, jnp.asarray(cost), z0, jnp.asarray(cost0))
        assert bool(worse) is back
        np.testing.assert_array_equal(out, z0 if back else z)
        assert float(c) == (cost0 if back else cost)
    from brdffit.fit.varpro import COST_FLOOR

    # rounding: a polish started at a zero-residual optimum ends a few ulps higher, and a 1e-12 relative rise
    for cost, cost0 in ((COST_FLOOR * 0.5, 0.0), (1.0 + 1e-12, 1.0)):
        assert not bool(not_above_start(z, jnp.asarray(cost), z0, jnp.asarray(cost0))[2])
    out, c, worse = not_above_start(z, jnp.asarray(1.0), z0, jnp.asarray(np.nan))  # no finite start: keep the run
    assert not bool(worse) and float(c) == 1.0


def _box_state(jtj, grad, free=None, s_term=None):
    from brdffit.fit.solver import _BoxState

    p = grad.shape[0]
    free = jnp.ones((p,)) if free is None else jnp.asarray(free, float)
    s_term = jnp.zeros((p, p)) if s_term is None else s_term
    mask = free[:, None] * free[None, :]
    return _BoxState(jnp.zeros((p,)), jtj * mask, grad * free, free, s_term, grad, jnp.asarray(True),
                     jnp.asarray(1.0))


def test_the_decrement_is_what_the_model_can_still_gain():
    """On a linear problem the Gauss–Newton decrement gᵀ(JᵀJ)⁻¹g is exactly ‖r‖² minus the least-squares
    minimum; an active coordinate is left out; a direction the model cannot see gives +inf (never a stop)."""
    from brdffit.fit.solver import BoxDescent

    rng = np.random.default_rng(3)
    a, b, y = rng.normal(size=(40, 3)), rng.normal(size=40), rng.normal(size=3)
    r = a @ y - b
    best = np.linalg.lstsq(a, b, rcond=None)[0]
    dec = float(BoxDescent().decrement(_box_state(jnp.asarray(a.T @ a), jnp.asarray(a.T @ r))))
    assert abs(dec - (r @ r - np.sum((a @ best - b) ** 2))) <= 1e-12 * (r @ r)
    # coordinate 2 active: the minimum over the first two with the third held
    dec2 = float(BoxDescent().decrement(_box_state(jnp.asarray(a.T @ a), jnp.asarray(a.T @ r), free=[1, 1, 0])))
    best2 = np.linalg.lstsq(a[:, :2], b - a[:, 2] * y[2], rcond=None)[0]
    assert abs(dec2 - (r @ r - np.sum((a[:, :2] @ best2 + a[:, 2] * y[2] - b) ** 2))) <= 1e-12 * (r @ r)
    # singular JᵀJ with the gradient along its null direction
    jtj = jnp.diag(jnp.asarray([1.0, 1.0, 0.0]))
    assert np.isinf(float(BoxDescent().decrement(_box_state(jtj, jnp.asarray([0.1, 0.2, 0.3])))))
    assert float(BoxDescent().decrement(_box_state(jtj, jnp.asarray([0.1, 0.2, 0.0])))) == 0.1**2 + 0.2**2


EXP_START = jnp.asarray([0.3, 0.3, 0.3])


def _exp_residual(noise=0.0):
    """The residual of a large-residual exponential fit (3 params in the box), with a multiplicative rounding-like
    noise of relative size `noise` (the Jacobian is exact)."""
    import jax

    t = jnp.linspace(0.0, 1.0, 200)
    data = 0.7 * jnp.exp(-1.3 * t) + 0.2 * jnp.cos(9.0 * t)  # not in the model: a large residual

    def residual(u, _):
        model = u[0] * jnp.exp(-3.0 * u[1] * t) + u[2]
        r = model - data
        return r * (1.0 + noise * jax.lax.stop_gradient(jnp.sin(1e7 * jnp.sum(u) + 3.0 * t)))

    return residual


def _noisy_fit(dtol, noise):
    """LM from EXP_START on `_exp_residual(noise)`: returns (steps, cost)."""
    import optimistix as optx

    from brdffit.fit.solver import solver

    residual = _exp_residual(noise)
    sol = optx.least_squares(residual, solver(1e-10, 1e-5, dtol=dtol), EXP_START, max_steps=200, throw=False)
    return int(sol.stats["num_steps"]), float(jnp.sum(residual(sol.value, None) ** 2))


def test_the_decrement_stop_ends_a_run_within_dtol_of_its_optimum():
    """The decrement stop (dtol) ends a run once the model predicts at most dtol·cost left to gain: in fewer steps
    than the ftol/xtol rule alone, at a cost within dtol (plus the residual's noise) of the optimum — exact and with
    a multiplicative noise of 1e-8 in the residual (docs/fitting.md, "Termination")."""
    n_clean, c_clean = _noisy_fit(None, 0.0)
    for noise in (0.0, 1e-8):
        n_plain, _ = _noisy_fit(None, noise)
        n_dtol, c_dtol = _noisy_fit(1e-9, noise)
        assert n_dtol < n_plain
        assert abs(c_dtol - c_clean) <= (1e-9 + 2 * noise) * c_clean


def test_a_runs_costs_are_those_of_its_start_and_its_result():
    """`run_costs` (the costs `not_above_start` compares, read from the solver's own evaluations instead of two
    more passes over the bins) are ‖r‖² at the start point and at the returned point: exactly for a plain
    residual, and to rounding for the fitter's compressed residual against the projection's own cost
    (brdffit.fit.varpro), in a run that moves and in one stopped after its first step (it returns its start)."""
    import optimistix as optx

    from brdffit.fit import engine
    from brdffit.fit.solver import run_costs, solver
    from brdffit.fit.varpro import target
    from brdffit.measure import measurement_set
    from brdffit.models import get_model

    residual = _exp_residual()
    sol = optx.least_squares(residual, solver(1e-10, 1e-5), EXP_START, max_steps=200, throw=False)
    cost0, cost = run_costs(sol)
    assert int(sol.stats["num_steps"]) > 3
    assert float(cost0) == float(jnp.sum(residual(EXP_START, None) ** 2))
    assert float(cost) == float(jnp.sum(residual(sol.value, None) ** 2)) < float(cost0)

    model = get_model("ggx")
    mset = measurement_set((1, 6, 12))
    truth = model.params_from({"kd": [0.1, 0.2, 0.3], "ks": [0.5, 0.4, 0.3], "alpha": 0.2})
    tg = target(mset, model.eval(truth, mset.wi, mset.wo) * (1.0 + 0.1 * jnp.cos(40.0 * mset.wi[:, :1])))
    proj = engine.projection(model)
    start = jnp.asarray([0.3, 0.6])
    for steps in (200, 1):
        sol = optx.least_squares(proj.compressed_residual(), solver(1e-10, 1e-5), start, args=tg, max_steps=steps,
                                 throw=False)
        cost0, cost = run_costs(sol)
        np.testing.assert_allclose(float(cost0), float(proj.cost(start, tg)), rtol=1e-12)
        np.testing.assert_allclose(float(cost), float(proj.cost(sol.value, tg)), rtol=1e-12)
