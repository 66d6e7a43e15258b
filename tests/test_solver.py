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
