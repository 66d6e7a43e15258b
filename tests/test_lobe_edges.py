"""Lobes at the edges of their domain: Lafortune at Cxy = Cz = 0, Ward-Dür at grazing cosines down to 1e-300.

Values and jax.grad must be finite there (a NaN tangent poisons a whole batched fit); where the formula is
well defined the value must still be the formula's (checked against a log-space numpy transcription).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.models.classic import lafortune_lobe, ward_duer_lobe

WI = np.array([0.3, 0.1, np.sqrt(1 - 0.1)])
WO = np.array([-0.2, 0.2, np.sqrt(1 - 0.08)])


def _finite_tree(tree):
    return all(bool(np.all(np.isfinite(np.asarray(v)))) for v in jax.tree_util.tree_leaves(tree))


@pytest.mark.parametrize("cxy, cz", [(0.0, 0.0), (1e-200, 0.0), (0.0, 1e-300), (-1e-160, 1e-160)])
def test_lafortune_finite_value_and_grad_at_vanishing_coefficients(cxy, cz):
    f = lambda p: lafortune_lobe(p, jnp.asarray(WI), jnp.asarray(WO))[0]
    p = {"cxy": jnp.float64(cxy), "cz": jnp.float64(cz), "n": jnp.float64(10.0)}
    assert float(f(p)) == 0.0  # defined as 0 where (Cxy, Cz) gives no direction
    g = jax.grad(f)(p)
    assert _finite_tree(g), g


def test_lafortune_unchanged_away_from_zero():
    """The guard changes nothing where max(|Cxy|, |Cz|) > 1e-150: the lobe is scale invariant in (Cxy, Cz)
    and equals (n+2)/(2π) (base/max|C|)^n (Lafortune et al. 1997, Eq. 3, Ngan et al. 2005 normalisation)."""
    f = lambda p: lafortune_lobe(p, jnp.asarray(WI), jnp.asarray(WO))[0]
    n = 7.0
    base = -(WI[0] * WO[0] + WI[1] * WO[1]) + WI[2] * WO[2]
    want = (n + 2) / (2 * np.pi) * base**n
    for s in (1.0, 1e-3, 1e-100):
        p = {"cxy": jnp.float64(-s), "cz": jnp.float64(s), "n": jnp.float64(n)}
        np.testing.assert_allclose(float(f(p)), want, rtol=1e-12)
        assert _finite_tree(jax.grad(f)(p))


def _grazing_mirror_pair(c):
    s = np.sqrt(1.0 - c * c)
    return jnp.array([s, 0.0, c]), jnp.array([-s, 0.0, c])  # mirror pair: h = +z, tan θh = 0


@pytest.mark.parametrize("c", [1e-80, 1e-100, 1e-150, 1e-155, 1e-160, 1e-200, 1e-300])
@pytest.mark.parametrize("alpha", [0.001, 0.1, 1.0])
def test_ward_duer_finite_value_and_grad_at_grazing_cosines(c, alpha):
    wi, wo = _grazing_mirror_pair(c)
    f = lambda p, wi, wo: ward_duer_lobe(p, wi, wo)[0]
    p = {"alpha": jnp.float64(alpha)}
    v = float(f(p, wi, wo))
    # exp(−tan²θh/α²)/(4π α² cos θi cos θo) with tan θh = 0 and each cosine floored at 1e-90 (docstring)
    cc = max(c, 1e-90) ** 2
    want = np.exp(-np.log(4 * np.pi * alpha**2) - np.log(cc))
    assert np.isfinite(v) and v == pytest.approx(want, rel=1e-10)
    assert _finite_tree(jax.grad(f)(p, wi, wo))
    assert _finite_tree(jax.grad(f, argnums=(1, 2))(p, wi, wo))


@pytest.mark.parametrize("c", [1e-150, 1e-160, 1e-300])
def test_ward_duer_grazing_retro_pair_is_zero_with_finite_grad(c):
    """wi = wo at grazing incidence: tan²θh ≈ 1/c² → the exponential is 0 (exactly, in float64)."""
    wi, _ = _grazing_mirror_pair(c)
    f = lambda p, w: ward_duer_lobe(p, w, w)[0]
    p = {"alpha": jnp.float64(0.3)}
    assert float(f(p, wi)) == 0.0
    assert _finite_tree(jax.grad(f)(p, wi)) and _finite_tree(jax.grad(f, argnums=1)(p, wi))


def test_ward_duer_matches_the_formula_at_ordinary_angles():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(200, 2, 3))
    v[..., 2] = np.abs(v[..., 2]) + 0.05
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    wi, wo = v[:, 0], v[:, 1]
    alpha = 0.2
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
    tan2 = (h[:, 0] ** 2 + h[:, 1] ** 2) / h[:, 2] ** 2
    want = np.exp(-tan2 / alpha**2) / (4 * np.pi * alpha**2 * wi[:, 2] * wo[:, 2])
    got = np.asarray(ward_duer_lobe({"alpha": jnp.float64(alpha)}, jnp.asarray(wi), jnp.asarray(wo)))[:, 0]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def test_ward_duer_finite_at_random_grazing_pairs():
    rng = np.random.default_rng(17)
    n = 400
    c = 10.0 ** rng.uniform(-300, -1, size=(n, 2))
    phi = rng.uniform(0, 2 * np.pi, size=(n, 2))
    s = np.sqrt(1 - c**2)
    w = np.stack([s * np.cos(phi), s * np.sin(phi), c], axis=-1)
    wi, wo = jnp.asarray(w[:, 0]), jnp.asarray(w[:, 1])
    f = lambda p, wi, wo: jnp.sum(ward_duer_lobe(p, wi, wo)[:, 0])
    for alpha in (0.001, 0.3):
        p = {"alpha": jnp.float64(alpha)}
        assert np.all(np.isfinite(np.asarray(ward_duer_lobe(p, wi, wo))))
        assert _finite_tree(jax.grad(f, argnums=(0, 1, 2))(p, wi, wo))
