"""The renderer's float32 sine, cosine and arc tangents (brdffit.render.fastmath) against numpy in float64, and the
environment map's cell search against numpy's searchsorted."""

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.render import environment as envs
from brdffit.render import fastmath as fm

ULP1 = 2.0**-23  # one float32 ulp at 1


def test_sincos_turns_is_within_two_ulps():
    t = np.concatenate([np.random.default_rng(0).uniform(-2, 2, 100_000), np.linspace(-1, 1, 8001)]).astype(np.float32)
    s, c = (np.asarray(v, np.float64) for v in jax.jit(fm.sincos_turns)(t))
    t64 = t.astype(np.float64)
    assert np.abs(s - np.sin(2 * np.pi * t64)).max() < 2 * ULP1
    assert np.abs(c - np.cos(2 * np.pi * t64)).max() < 2 * ULP1
    # the quarter turns land exactly on the axes
    s, c = (np.asarray(v) for v in fm.sincos_turns(jnp.asarray([0.0, 0.25, 0.5, 0.75, -0.25], jnp.float32)))
    np.testing.assert_array_equal(np.round(s), [0, 1, 0, -1, -1])
    np.testing.assert_array_equal(np.round(c), [1, 0, -1, 0, 0])
    np.testing.assert_allclose(np.asarray(fm.cos(jnp.asarray([0.0, 1.0, 3.0], jnp.float32))), np.cos([0, 1, 3]),
                               atol=3 * ULP1)


def test_atan2_is_within_three_ulps_of_pi():
    rng = np.random.default_rng(1)
    y, x = rng.normal(size=(2, 100_000)).astype(np.float32)
    y[:4], x[:4] = 0.0, [1.0, -1.0, 0.0, 2.0]  # the axes and the origin
    x[4:8], y[4:8] = 0.0, [1.0, -1.0, 3.0, -0.5]
    x[8:12] = y[8:12] = [1.0, -1.0, 1e-30, 7.0]  # the diagonals
    got = np.asarray(jax.jit(fm.atan2)(y, x), np.float64)
    assert np.abs(got - np.arctan2(y.astype(np.float64), x.astype(np.float64))).max() < 3 * np.pi * ULP1
    # the map's polar angle θ = atan2(√(x² + z²), y), as `Environment._uv` takes it: arccos(y) for unit vectors
    u = np.linspace(-1, 1, 100_001).astype(np.float32)
    got = np.asarray(jax.jit(fm.atan2)(np.sqrt(np.maximum(0, 1 - u.astype(np.float64) ** 2)).astype(np.float32), u),
                     np.float64)
    assert np.abs(got - np.arccos(u.astype(np.float64))).max() < 3 * np.pi * ULP1


def test_the_cell_search_is_numpys_searchsorted():
    rng = np.random.default_rng(2)
    for n in (1, 2, 7, 256, 512):
        table = np.sort(rng.random(3 * n)).astype(np.float32).reshape(3, n)
        table[:, -1] = 1.0
        row = rng.integers(0, 3, 5000)
        u = rng.random(5000).astype(np.float32)
        u[:3] = table[row[:3], 0]  # ties: an entry equal to u counts
        got = np.asarray(jax.jit(envs._count_le, static_argnums=2)(jnp.asarray(table.ravel()), jnp.asarray(row * n), n,
                                                                  jnp.asarray(u)))
        want = np.minimum([np.searchsorted(table[r], v, side="right") for r, v in zip(row, u, strict=True)], n - 1)
        np.testing.assert_array_equal(got, want)
