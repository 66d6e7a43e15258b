"""The renderer's low-discrepancy sampler (brdffit.render.sobol): the Sobol' generators against a plain-Python
reference, the (0, m, 2)-net property of every pixel's power-of-two prefixes, the in-block shuffle, the
decorrelation of pixels and dimension pairs (padding), the quadrature gain over random numbers, jit/vmap."""

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.render import sampling as smp
from brdffit.render import sobol

U32 = jnp.uint32
KEYS = [int(smp.key(p, 7)) for p in (0, 1, 4095)]


def _np(x):
    return np.asarray(x)


# the jitted samplers, everything traced (one compilation per input shape)
_s2 = jax.jit(sobol.sample_2d)
_s1 = jax.jit(sobol.sample_1d)


# ---------------------------------------------------------------- plain-Python reference


def _directions():
    """Direction numbers of Sobol' dimension 2 (Joe & Kuo: s = 1, polynomial x + 1, m_1 = 1) as 32-bit
    fractions: v_1 = 2^31, v_k = v_(k-1) ^ (v_(k-1) >> 1)."""
    v = [1 << 31]
    for _ in range(31):
        v.append(v[-1] ^ (v[-1] >> 1))
    return v


def _ref_sobol0(i):
    return int(f"{i:032b}"[::-1], 2)


def _ref_sobol1(i):
    out = 0
    for j, vj in enumerate(_directions()):
        if (i >> j) & 1:
            out ^= vj
    return out


def test_direction_numbers_are_the_pascal_matrix_mod_2():
    for j, vj in enumerate(_directions()):
        assert all(((vj >> (31 - r)) & 1) == math.comb(j, r) % 2 for r in range(32))


def test_sobol0_and_sobol1_match_the_reference():
    rng = np.random.default_rng(0)
    idx = list(range(1024)) + [int(x) for x in rng.integers(0, 2**32, 256, dtype=np.uint64)] + [2**32 - 1, 2**31]
    arr = jnp.asarray(np.array(idx, dtype=np.uint32))
    assert _np(sobol.sobol0(arr)).tolist() == [_ref_sobol0(i) for i in idx]
    assert _np(sobol.sobol1(arr)).tolist() == [_ref_sobol1(i) for i in idx]


def test_sobol_matches_scipy_in_gray_code_order():
    qmc = pytest.importorskip("scipy.stats.qmc")
    ref = qmc.Sobol(2, scramble=False).random(1024)  # point n of scipy is point n ^ (n >> 1) of the direct form
    n = np.arange(1024, dtype=np.uint32)
    g = jnp.asarray(n ^ (n >> 1))
    np.testing.assert_array_equal(_np(sobol.sobol0(g)) / 2.0**32, ref[:, 0])
    np.testing.assert_array_equal(_np(sobol.sobol1(g)) / 2.0**32, ref[:, 1])


def test_dimensions_2_and_3_match_scipy_in_gray_code_order():
    """sobol2, sobol3 are Joe & Kuo's dimensions 3 and 4 (scipy's Sobol' columns 2 and 3)."""
    qmc = pytest.importorskip("scipy.stats.qmc")
    ref = qmc.Sobol(4, scramble=False).random(1024)
    n = np.arange(1024, dtype=np.uint32)
    g = jnp.asarray(n ^ (n >> 1))
    np.testing.assert_array_equal(_np(sobol.sobol2(g)) / 2.0**32, ref[:, 2])
    np.testing.assert_array_equal(_np(sobol.sobol3(g)) / 2.0**32, ref[:, 3])


# ---------------------------------------------------------------- nets


def _is_net(u, v, m):
    """One point of (u, v) in every elementary interval [a/2^p, (a+1)/2^p) x [b/2^q, (b+1)/2^q), p + q = m."""
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    if len(u) != 2**m:
        return False
    for p in range(m + 1):
        cells = np.floor(u * 2**p).astype(np.int64) * 2 ** (m - p) + np.floor(v * 2 ** (m - p)).astype(np.int64)
        if len(np.unique(cells)) != 2**m:
            return False
    return True


def test_unscrambled_pair_is_a_0_2_sequence():
    i = jnp.arange(512, dtype=U32)
    u, v = _np(sobol.to_float(sobol.sobol0(i))), _np(sobol.to_float(sobol.sobol1(i)))
    for m in range(1, 10):
        for start in range(0, 512, 2**m):
            assert _is_net(u[start : start + 2**m], v[start : start + 2**m], m)


def _t_value(points, m):
    """The smallest t for which the 2^m points (n, s) in [0, 1)^s are a (t, m, s)-net in base 2: 2^t points in
    every elementary interval of volume 2^(t−m)."""
    x = np.asarray(points, np.float64)
    s = x.shape[1]
    for t in range(m + 1):
        k = m - t
        splits = [c for c in itertools.product(range(k + 1), repeat=s) if sum(c) == k]
        if all(np.unique(np.stack([np.floor(x[:, d] * 2 ** c[d]) for d in range(s)], -1), axis=0,
                         return_counts=True)[1].max() == 2**t for c in splits):
            return t
    return m


@pytest.mark.parametrize("block_log2", [8, 32])
def test_the_4d_sequence_is_stratified_jointly(block_log2):
    """Every pixel's power-of-two prefixes of `sample_4d`: dimensions (0, 1) a (0, m, 2)-net, (2, 3) a (1, m, 2)-net,
    all four a (t, m, 4)-net with t ≤ 3 (the unscrambled sequence's own t-values; Owen scrambling and the
    shuffle keep them). Padded pairs are only nets pair by pair: their 4-D t-value is worse."""
    idx = jnp.arange(1024, dtype=U32)
    f4 = jax.jit(sobol.sample_4d, static_argnums=2)
    for k in KEYS:
        u = np.stack([_np(a) for a in f4(U32(k), idx, block_log2)], -1)
        assert np.all((u >= 0) & (u < 1))
        for m in (4, 6, 8, 10):
            block = u[: 2**m]
            assert _t_value(block[:, :2], m) == 0, (k, m)
            assert _t_value(block[:, 2:], m) <= 1, (k, m)
            assert _t_value(block, m) <= 3, (k, m)
        if block_log2 == 32:  # the tracer's jitter: dimensions (2, 3); its first-step lobe pair: (0, 1)
            np.testing.assert_array_equal(np.stack([_np(a) for a in sobol.jitter(U32(k), idx)], -1), u[:, 2:])
            padded_lobe = np.stack([_np(a) for a in _s2(U32(k), idx, sobol.DIMS_PER_STEP + 2, 32)], -1)
            for step, want in ((0, u[:, :2]), (1, padded_lobe)):  # later steps: their padded lobe pair
                got = sobol.step_numbers((U32(k), idx, jnp.asarray(step, U32)))[2:4]
                np.testing.assert_array_equal(np.stack([_np(a) for a in got], -1), want)
    padded = np.stack([_np(a) for d in (1, 2) for a in _s2(U32(KEYS[0]), idx, d, 32)], -1)
    assert _t_value(padded[:256], 8) > 3


@pytest.mark.parametrize("block_log2", [0, 1, 3, 5, 8, 12, 32])
def test_every_power_of_two_prefix_of_a_pixel_is_a_0_m_2_net(block_log2):
    idx = jnp.arange(512, dtype=U32)
    for k in KEYS:
        for dim in (0, 1, 5):
            u, v = (_np(a) for a in _s2(U32(k), idx, dim, block_log2))
            assert np.all((u >= 0) & (u < 1) & (v >= 0) & (v < 1))
            for m in range(2, 9):
                assert _is_net(u[: 2**m], v[: 2**m], m), (k, dim, block_log2, m)
                assert _is_net(u[2**m : 2 ** (m + 1)], v[2**m : 2 ** (m + 1)], m)  # the next aligned block too
            x = _np(_s1(U32(k), idx, dim, block_log2))
            for m in range(1, 10):
                assert len(np.unique(np.floor(x[: 2**m] * 2**m))) == 2**m


def test_owen_scramble_is_a_nested_bijection():
    x = jnp.arange(1 << 16, dtype=U32) << U32(16)  # every 16-bit prefix once
    for seed in (0, 1, 0xDEADBEEF):
        y = _np(sobol.owen_scramble(x, seed))
        assert len(np.unique(y >> 16)) == 1 << 16  # a bijection on the top 16 digits
        xs = _np(x)
        for t in (1, 4, 11):  # points sharing their top t digits still share them (nested)
            same = (xs[:-1] >> (32 - t)) == (xs[1:] >> (32 - t))
            assert np.all(((y[:-1] >> (32 - t)) == (y[1:] >> (32 - t)))[same])
    # and it randomises: the first digit of 0 is flipped for about half of the seeds
    top = _np(sobol.owen_scramble(jnp.zeros(4096, U32), smp.key(jnp.arange(4096)))) >> 31
    assert abs(top.mean() - 0.5) < 0.05


# ---------------------------------------------------------------- shuffle


@pytest.mark.parametrize("block_log2", [3, 6, 8])
def test_shuffle_permutes_within_each_block(block_log2):
    n = 2**block_log2
    for k in KEYS:
        for dim in (0, 3):
            s_shuf, s_x, s_y = sobol.pair_seeds(U32(k), dim)
            for block in (0, 5):
                idx = jnp.arange(block * n, (block + 1) * n, dtype=U32)
                sh = _np(sobol.shuffle(idx, s_shuf, block_log2))
                assert sorted(sh.tolist()) == _np(idx).tolist()
                assert np.any(sh != _np(idx))
                u, v = (_np(a) for a in sobol.sample_2d(U32(k), idx, dim, block_log2))
                # the same block of the scrambled sequence, computed without the shuffle (the composite path)
                ru = _np(sobol.to_float(sobol.owen_scramble(sobol.sobol0(idx), s_x)))
                rv = _np(sobol.to_float(sobol.owen_scramble(sobol.sobol1(idx), s_y)))
                assert sorted(zip(u.tolist(), v.tolist(), strict=True)) == sorted(
                    zip(ru.tolist(), rv.tolist(), strict=True)
                )
                assert not (np.array_equal(u, ru) and np.array_equal(v, rv))  # but in another order
    # each pixel and pair gets its own order
    idx = jnp.arange(256, dtype=U32)
    seeds = [sobol.pair_seeds(U32(k), d)[0] for k in KEYS for d in (0, 1)]
    orders = {tuple(_np(sobol.shuffle(idx, s, 8)).tolist()) for s in seeds}
    assert len(orders) == len(seeds)


# ---------------------------------------------------------------- decorrelation


def test_pixels_and_dimension_pairs_are_decorrelated():
    keys = smp.key(jnp.arange(4096), 3)
    for index in (0, 1, 17, 1000):
        u0, v0 = (_np(a) for a in _s2(keys, U32(index), 0, 8))
        u1, v1 = (_np(a) for a in _s2(keys, U32(index), 1, 8))
        w = _np(_s1(keys, U32(index), 0, 8))
        cols = np.stack([u0, v0, u1, v1, w])
        c = np.corrcoef(cols)
        assert np.max(np.abs(c - np.eye(5))) < 0.06, (index, c)
        for x in cols:  # the pixels see different points (24-bit values: rare collisions)
            assert len(np.unique(x)) > 4080
        assert not np.array_equal(u1, u0)

    # within one pixel, over its 256 samples, the first coordinates of two pairs are unrelated (padding)...
    idx = jnp.arange(256, dtype=U32)[:, None]
    k64 = keys[None, :64]
    a = _np(_s2(k64, idx, 0, 8)[0])
    b = _np(_s2(k64, idx, 1, 8)[0])
    r = np.array([np.corrcoef(a[:, p], b[:, p])[0, 1] for p in range(64)])
    assert abs(r.mean()) < 0.03 and np.abs(r).mean() < 0.1
    # ...which needs the per-pair shuffle: with one shared shuffle the pairs are strongly correlated
    sa, xa, _ = sobol.pair_seeds(k64, 0)
    _, xb, _ = sobol.pair_seeds(k64, 1)
    shared = sobol.shuffle(idx, sa, 8)
    a2 = _np(sobol.to_float(sobol.scrambled_sobol_2d(shared, xa, xa)[0]))
    b2 = _np(sobol.to_float(sobol.scrambled_sobol_2d(shared, xb, xb)[0]))
    r2 = np.array([np.corrcoef(a2[:, p], b2[:, p])[0, 1] for p in range(64)])
    assert np.abs(r2).mean() > 0.3

    # everything is uniform on [0, 1)
    allv = np.concatenate(
        [_np(x).ravel() for d in range(4) for x in _s2(keys[None, :256], jnp.arange(64, dtype=U32)[:, None], d, 8)]
    )
    assert np.all((allv >= 0) & (allv < 1))
    assert abs(allv.mean() - 0.5) < 0.005
    assert abs(allv.var() - 1 / 12) < 0.002


# ---------------------------------------------------------------- quadrature


def _gauss_1d(mu, s):
    return s * math.sqrt(math.pi / 2) * (math.erf((1 - mu) / (s * math.sqrt(2))) + math.erf(mu / (s * math.sqrt(2))))


FUNCS = {
    "gaussian bump": (
        lambda u, v: np.exp(-((u - 0.4) ** 2 + (v - 0.6) ** 2) / (2 * 0.15**2)),
        _gauss_1d(0.4, 0.15) * _gauss_1d(0.6, 0.15),
    ),
    "u v": (lambda u, v: u * v, 0.25),
}


@pytest.mark.parametrize("name", list(FUNCS))
def test_integrating_a_smooth_function_beats_random_numbers(name):
    f, exact = FUNCS[name]
    n, npix = 256, 64
    keys = smp.key(jnp.arange(npix), 11)[None, :]
    idx = jnp.arange(n, dtype=U32)[:, None]
    u, v = (_np(a).astype(np.float64) for a in _s2(keys, idx, 3, 8))
    err_qmc = f(u, v).mean(axis=0) - exact
    kr = smp.key(jnp.arange(npix)[None, :], jnp.arange(n)[:, None], 11)
    ur, vr = (_np(smp.uniform(kr, s)).astype(np.float64) for s in (0, 1))
    err_mc = f(ur, vr).mean(axis=0) - exact
    rms_qmc, rms_mc = np.sqrt(np.mean(err_qmc**2)), np.sqrt(np.mean(err_mc**2))
    assert rms_qmc * 5 < rms_mc, (rms_qmc, rms_mc)
    assert abs(err_qmc.mean()) < 3 * rms_qmc / math.sqrt(npix) + 1e-6  # unbiased (Owen scrambling)


# ---------------------------------------------------------------- jit / vmap


def test_jit_and_vmap_agree_with_the_elementwise_call():
    keys = smp.key(jnp.arange(100), 5)
    u, v = sobol.sample_2d(keys, 37, 2, 8)
    assert u.dtype == jnp.float32 and u.shape == keys.shape
    uj, vj = jax.jit(lambda k: sobol.sample_2d(k, 37, 2, 8))(keys)
    uv, vv = jax.vmap(lambda k: sobol.sample_2d(k, U32(37), 2, 8))(keys)
    for a, b in ((u, uj), (v, vj), (u, uv), (v, vv)):
        np.testing.assert_array_equal(_np(a), _np(b))
    # a scalar call is one entry of the array call, and vmapping over the index with a scalar key works too
    us, vs = sobol.sample_2d(keys[9], U32(37), 2, 8)
    assert us.shape == () and float(us) == float(u[9]) and float(vs) == float(v[9])
    idx = jnp.arange(64, dtype=U32)
    ui, _ = jax.vmap(lambda i: sobol.sample_2d(keys[0], i, 2, 8))(idx)
    np.testing.assert_array_equal(_np(ui), _np(sobol.sample_2d(keys[0], idx, 2, 8)[0]))
    w = jax.jit(jax.vmap(sobol.sample_1d, in_axes=(0, None, None, None)))(keys, U32(3), 1, 8)
    np.testing.assert_array_equal(_np(w), _np(sobol.sample_1d(keys, 3, 1, 8)))
    assert w.dtype == jnp.float32
