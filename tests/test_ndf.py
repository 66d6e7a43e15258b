"""NDFs and Smith Λ: normalisation, projected-area identity, G orderings, numerical safety under jvp."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate

import brdffit  # noqa: F401  (enables float64)
from brdffit.terms import ndf, shadowing

ALPHAS = (0.05, 0.2, 0.6)
GAMMAS = (1.0, 1.5, 2.0, 3.0)


def _gl(a, b, n):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * (x + 1) + a, 0.5 * (b - a) * w


_JIT = {f: jax.jit(f) for f in (ndf.d_beckmann, ndf.d_ggx, ndf.d_phong, ndf.d_gtr)}
_LJIT = {f: jax.jit(f) for f in (ndf.lambda_beckmann, ndf.lambda_ggx, ndf.lambda_gtr)}


def projected_area(d, shape, alpha):
    """∫ D(m) (n·m) dω = π ∫₀^∞ D(u)/(1+u)² du with u = tan²θ = e^s: Gauss–Legendre in s, which resolves a
    peak of width α² in u (and the heavy tails) with no special casing."""
    lo = min(np.log(alpha**2), 0.0) - 40.0
    hi = max(np.log(alpha**2), 0.0) + 40.0
    s, w = _gl(lo, hi, 800)
    u = np.exp(s)
    cos = 1.0 / np.sqrt(1.0 + u)
    v = np.asarray(_JIT[d](jnp.asarray(cos), *shape))
    return np.pi * np.sum(w * v * u / (1.0 + u) ** 2)


def _ndf_cases():
    for a in ALPHAS:
        yield "beckmann", a, ndf.d_beckmann, (a,)
        yield "ggx", a, ndf.d_ggx, (a,)
        yield "phong", a, ndf.d_phong, (2.0 / a**2 - 2.0,)
        for g in GAMMAS:
            yield f"gtr{g}", a, ndf.d_gtr, (a, g)


@pytest.mark.parametrize("name,alpha,d,shape", list(_ndf_cases()))
def test_ndf_normalised(name, alpha, d, shape):
    err = abs(projected_area(d, shape, alpha) - 1.0)
    assert err < 1e-3
    assert err < 1e-8  # and much tighter than asked (the rule is accurate to ~1e-12)


def test_ndf_zero_below_and_finite_at_ends():
    c = jnp.array([-1.0, -0.3, 0.0, 1e-300, 1e-8, 0.5, 1.0])
    for name, (d, _) in ndf.NDFS.items():
        shape = {"phong": (50.0,), "gtr": (0.2, 1.5)}.get(name, (0.2,))
        v = np.asarray(d(c, *shape))
        assert np.all(np.isfinite(v)), name
        assert np.all(v[:3] == 0.0), name
        assert np.all(v >= 0.0), name


def test_gtr_special_cases():
    c = jnp.linspace(0.01, 1.0, 50)
    for a in ALPHAS:
        np.testing.assert_allclose(ndf.d_gtr(c, a, 2.0), ndf.d_ggx(c, a), rtol=1e-12)
        # γ = 1 (Burley's GTR1): c = (α² − 1)/(π ln α²)
        a2 = a * a
        ref = (a2 - 1) / (np.pi * np.log(a2) * (1 + (a2 - 1) * np.asarray(c) ** 2))
        np.testing.assert_allclose(ndf.d_gtr(c, a, 1.0), ref, rtol=1e-12)
        # continuity through γ = 1 and α = 1
        np.testing.assert_allclose(ndf.d_gtr(c, a, 1.0 + 1e-9), ref, rtol=1e-7)
    np.testing.assert_allclose(ndf.d_gtr(c, 1.0, 1.7), np.full(50, 1 / np.pi), rtol=1e-12)
    np.testing.assert_allclose(ndf.d_gtr(c, 1.0 + 1e-10, 1.0), np.full(50, 1 / np.pi), rtol=1e-8)


# ------------------------------------------------------------------------------------- Smith Λ


def _np_d(name, a, gamma=None):
    """Textbook formulas in numpy (independent of brdffit), as functions of θm."""
    if name == "ggx":
        return lambda t: a**2 / (np.pi * np.cos(t) ** 4 * (a**2 + np.tan(t) ** 2) ** 2)
    if name == "beckmann":
        return lambda t: np.exp(-(np.tan(t) ** 2) / a**2) / (np.pi * a**2 * np.cos(t) ** 4)
    if name == "phong":
        return lambda t: (a + 2) / (2 * np.pi) * np.cos(t) ** a
    if name == "gtr":
        a2 = a * a
        if gamma == 1.0:
            k = (a2 - 1) / (np.pi * np.log(a2))
        else:
            k = (gamma - 1) * (a2 - 1) / (np.pi * (1 - a2 ** (1 - gamma)))
        return lambda t: k / (a2 * np.cos(t) ** 2 + np.sin(t) ** 2) ** gamma
    raise KeyError(name)


def lambda_by_projected_area(d_theta, theta, scale):
    """Λ(θ) from ∫ ⟨ω·m⟩ D(m) dm = cos θ (1 + Λ(ω)) (Heitz 2014, Eq. 72), the azimuth of m in closed form:
    ∫₀^{2π} max(0, A + B cos φ) dφ = 2πA if A ≥ B else 2(A φ₀ + B sin φ₀), φ₀ = arccos(−A/B)."""

    def g(tm):
        a_ = np.cos(theta) * np.cos(tm)
        b_ = np.sin(theta) * np.sin(tm)
        if a_ >= b_:
            return 2 * np.pi * a_
        p0 = np.arccos(-a_ / b_)
        return 2 * (a_ * p0 + b_ * np.sin(p0))

    f = lambda tm: d_theta(tm) * np.sin(tm) * g(tm)
    kink = np.pi / 2 - theta
    pts = sorted({min(x, np.pi / 2) for x in (scale / 2, scale, 2 * scale, 4 * scale)} - {np.pi / 2})
    total = 0.0
    for lo, hi in ((0.0, kink), (kink, np.pi / 2)):
        inner = [p for p in pts if lo < p < hi]
        v, _ = integrate.quad(f, lo, hi, points=inner or None, epsabs=1e-13, epsrel=1e-12, limit=400)
        total += v
    return total / np.cos(theta) - 1.0


THETAS_DEG = (10.0, 30.0, 50.0, 70.0, 80.0, 85.0, 88.0)


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", ALPHAS)
def test_lambda_matches_projected_area(name, alpha):
    lam_fn = ndf.NDFS[name][1]
    th = np.radians(THETAS_DEG)
    ours = np.asarray(_LJIT[lam_fn](jnp.cos(jnp.asarray(th)), alpha))
    ref = np.array([lambda_by_projected_area(_np_d(name, alpha), t, alpha) for t in th])
    np.testing.assert_allclose(ours, ref, rtol=1e-4, atol=1e-4 * 1e-3)
    assert np.max(np.abs(ours - ref) / (1 + ref)) < 1e-7  # well within the 1e-4 asked


@pytest.mark.parametrize("gamma", [1.0, 1.5, 3.0])
@pytest.mark.parametrize("alpha", ALPHAS)
def test_lambda_gtr_numeric_matches_projected_area(gamma, alpha):
    th = np.radians(THETAS_DEG)
    ours = np.asarray(_LJIT[ndf.lambda_gtr](jnp.cos(jnp.asarray(th)), alpha, gamma))
    ref = np.array([lambda_by_projected_area(_np_d("gtr", alpha, gamma), t, alpha) for t in th])
    np.testing.assert_allclose(ours, ref, rtol=1e-4, atol=1e-7)


def test_lambda_gtr_gamma2_is_ggx_closed_form_and_numeric_agrees():
    th = np.radians([0.0, 1e-3, 10, 45, 80, 89, 89.9, 89.99])
    c = jnp.cos(jnp.asarray(th))
    for a in (0.02, 0.05, 0.2, 0.6, 1.0, 1.5):
        closed = np.asarray(ndf.lambda_ggx(c, a))
        np.testing.assert_array_equal(np.asarray(ndf.lambda_gtr(c, a, 2.0)), closed)
        num = np.asarray(ndf.lambda_gtr_numeric(c, a, 2.0))
        np.testing.assert_allclose(num, closed, rtol=1e-7, atol=1e-15)
        # the tangent in α at γ = 2 (taken from the rule) matches the closed form's
        t_num = jax.jvp(lambda a_: ndf.lambda_gtr(c, a_, 2.0), (a,), (1.0,))[1]
        t_closed = jax.jvp(lambda a_: ndf.lambda_ggx(c, a_), (a,), (1.0,))[1]
        np.testing.assert_allclose(t_num, t_closed, rtol=1e-6, atol=1e-15)


def test_lambda_phong_is_beckmann_at_equivalent_alpha_and_close_to_exact():
    th = np.radians([10.0, 45.0, 70.0, 85.0])
    c = jnp.cos(jnp.asarray(th))
    for n in (10.0, 100.0, 1000.0):
        a = np.sqrt(2 / (n + 2))
        np.testing.assert_allclose(ndf.lambda_phong(c, n), ndf.lambda_beckmann(c, a), rtol=1e-14)
        exact = np.array([lambda_by_projected_area(_np_d("phong", n), t, a) for t in th])
        ours = np.asarray(ndf.lambda_phong(c, n))
        # an approximation: |ΔG1| < 2.5% at n = 10, 0.25% at n = 100, 1e-5 at n = 1000 (θ ≤ 85°)
        tol = {10.0: 0.03, 100.0: 3e-3, 1000.0: 1e-4}[n]
        assert np.max(np.abs(1 / (1 + ours) - 1 / (1 + exact))) < tol


def test_lambda_limits():
    c = jnp.array([1.0, 0.0, -0.5, 0.5])
    for name, (_, lam) in ndf.NDFS.items():
        shape = {"phong": (50.0,), "gtr": (0.2, 1.5)}.get(name, (0.2,))
        v = np.asarray(lam(c, *shape))
        assert v[0] == 0.0 and v[1] == np.inf, name
        assert v[2] == pytest.approx(v[3], rel=1e-12), name  # uses |cos θ|
        assert np.all(v >= 0), name


# ----------------------------------------------------------------------------------------- G


def test_smith_g_forms():
    rng = np.random.default_rng(0)
    li, lo = rng.exponential(1.0, 1000), rng.exponential(1.0, 1000)
    li[:10] = 0.0
    lo[10:20] = np.inf
    g1i, g1o = shadowing.g1_smith(li), shadowing.g1_smith(lo)
    np.testing.assert_allclose(g1i, 1 / (1 + li), rtol=1e-15)
    sep = np.asarray(shadowing.g2_separable(li, lo))
    cor = np.asarray(shadowing.g2_height_correlated(li, lo))
    np.testing.assert_allclose(sep, g1i * g1o, rtol=1e-15)
    np.testing.assert_allclose(cor, 1 / (1 + li + lo), rtol=1e-15)
    # Heitz 2014 §6: separable ≤ height-correlated ≤ min(G1(wi), G1(wo)); equal where one Λ is 0
    assert np.all(sep <= cor + 1e-15)
    assert np.all(cor <= np.minimum(g1i, g1o) + 1e-15)
    assert np.all(sep[(li > 0) & (lo > 0) & np.isfinite(lo)] < cor[(li > 0) & (lo > 0) & np.isfinite(lo)])
    np.testing.assert_allclose(sep[:10], cor[:10], rtol=1e-15)


def _dirs(theta, phi):
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)


def test_geometric_g_forms():
    rng = np.random.default_rng(1)
    wi = _dirs(np.arccos(rng.uniform(0, 1, 500)), rng.uniform(0, 2 * np.pi, 500))
    wo = _dirs(np.arccos(rng.uniform(0, 1, 500)), rng.uniform(0, 2 * np.pi, 500))
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
    ci, co, ch, hw = wi[:, 2], wo[:, 2], h[:, 2], np.sum(h * wi, -1)
    np.testing.assert_allclose(shadowing.g_implicit(wi, wo), ci * co, rtol=1e-14)
    gv = np.asarray(shadowing.g_vgroove(wi, wo, h))
    np.testing.assert_allclose(gv, np.minimum(1, np.minimum(2 * ch * co / hw, 2 * ch * ci / hw)), rtol=1e-14)
    assert np.all((gv >= 0) & (gv <= 1))
    np.testing.assert_allclose(shadowing.g_kelemen(wi, wo, h), ci * co / hw**2, rtol=1e-14)
    # normal incidence and exit: V-groove = 1
    z = np.array([[0.0, 0.0, 1.0]])
    assert float(shadowing.g_vgroove(z, z, z)[0]) == 1.0
    # below the horizon: 0
    below = np.array([[0.3, 0.0, -0.2]])
    assert float(shadowing.g_vgroove(below, z, z)[0]) == 0.0


# ------------------------------------------------------------------------------- AD safety


def test_jvp_finite_in_roughness():
    c = jnp.array([0.0, 1e-300, 1e-12, 1e-3, 0.3, 0.999999, 1.0])
    cases = [
        (ndf.d_beckmann, ndf.lambda_beckmann, (0.001,)),
        (ndf.d_beckmann, ndf.lambda_beckmann, (1.5,)),
        (ndf.d_ggx, ndf.lambda_ggx, (0.001,)),
        (ndf.d_ggx, ndf.lambda_ggx, (1.5,)),
        (ndf.d_phong, ndf.lambda_phong, (0.5,)),
        (ndf.d_phong, ndf.lambda_phong, (1e5,)),
        (ndf.d_phong, ndf.lambda_phong, (1e6,)),
        (ndf.d_gtr, ndf.lambda_gtr, (0.2, 1.0)),
        (ndf.d_gtr, ndf.lambda_gtr, (0.2, 2.0)),
        (ndf.d_gtr, ndf.lambda_gtr, (1.0, 1.0)),
        (ndf.d_gtr, ndf.lambda_gtr, (0.05, 3.0)),
    ]
    for d, lam, shape in cases:
        both = jax.jit(lambda *s, d=d, lam=lam: (d(c, *s), shadowing.g1_smith(lam(c, *s))))
        for k in range(len(shape)):
            tang = tuple(1.0 if j == k else 0.0 for j in range(len(shape)))
            (val, g), (dv, dg) = jax.jvp(both, shape, tang)
            assert np.all(np.isfinite(val)) and np.all(np.isfinite(dv)), (d.__name__, shape, k)
            # G1 (what models use) and its tangent are finite everywhere, also where Λ = inf
            assert np.all(np.isfinite(g)) and np.all(np.isfinite(dg)), (lam.__name__, shape, k)
            assert float(g[0]) == 0.0 and float(g[-1]) == 1.0
    # grad (reverse mode) is also NaN-free
    gr = jax.grad(lambda a: jnp.sum(shadowing.g1_smith(ndf.lambda_beckmann(c, a)) * ndf.d_beckmann(c, a)))(0.2)
    assert np.isfinite(gr)


def test_huge_phong_exponent():
    c = jnp.array([0.5, 0.99, 0.99999, 1.0])
    v = np.asarray(ndf.d_phong(c, 1e5))
    assert np.all(np.isfinite(v)) and v[0] == 0.0
    assert v[-1] == pytest.approx((1e5 + 2) / (2 * np.pi))
    assert v[2] == pytest.approx((1e5 + 2) / (2 * np.pi) * 0.99999**1e5, rel=1e-9)
