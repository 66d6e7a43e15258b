"""Anisotropic NDFs (brdffit.terms.ndf_aniso): normalisation, the projected-area identity that defines Smith's
Λ, equality with the isotropic siblings at αx = αy, and finite tangents."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import brdffit  # noqa: F401  (enables float64)
from brdffit.terms import ndf, ndf_after_ngan, ndf_aniso

GAMMA = 2.7  # a Student-t shape between GGX (2) and Beckmann (∞)
CASES = {
    "ggx": (ndf_aniso.d_ggx_aniso, ndf_aniso.lambda_ggx_aniso, (), ndf.d_ggx, ndf.lambda_ggx),
    "beckmann": (ndf_aniso.d_beckmann_aniso, ndf_aniso.lambda_beckmann_aniso, (), ndf.d_beckmann,
                 ndf.lambda_beckmann),
    "student-t": (ndf_aniso.d_student_t_aniso, ndf_aniso.lambda_student_t_aniso, (GAMMA,),
                  ndf_after_ngan.d_student_t, ndf_after_ngan.lambda_student_t),
}
ROUGHNESS = ((0.15, 0.5), (0.6, 0.25), (0.3, 0.3))


def _gl(a, b, n):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * (x + 1) + a, 0.5 * (b - a) * w


def _slope_quadrature(n_s=600, n_phi=1024):
    """Nodes m (K, 3) and weights of ∫ g(m) dω_m over the upper hemisphere, in slope space r = tan θ = e^s,
    φ: dω_m = m_z³ r dr dφ = m_z³ r² ds dφ (Gauss–Legendre in s and in φ)."""
    s, ws = _gl(-30.0, 12.0, n_s)
    phi, wp = _gl(0.0, 2.0 * np.pi, n_phi)
    r = np.exp(s)[:, None]
    mz = 1.0 / np.sqrt(1.0 + r**2)
    m = np.stack(np.broadcast_arrays(r * np.cos(phi) * mz, r * np.sin(phi) * mz, mz), axis=-1).reshape(-1, 3)
    w = (ws[:, None] * wp[None, :] * mz**3 * r**2).reshape(-1)
    return jnp.asarray(m), jnp.asarray(w)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("axy", ROUGHNESS)
def test_normalised(name, axy):
    """∫ D(m) (n·m) dω_m = 1 (Walter et al. 2007, Eq. 4)."""
    d_fn, _, extra, _, _ = CASES[name]
    m, w = _slope_quadrature()
    total = float(jnp.sum(w * d_fn(m, *axy, *extra) * m[:, 2]))
    assert abs(total - 1.0) < 1e-9


def _dir(theta, phi):
    return jnp.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("axy", ROUGHNESS[:2])
def test_lambda_is_the_projected_area_identity(name, axy):
    """∫ D(m) max(0, ω·m) dω_m = cos θ (1 + Λ(ω)) (Heitz 2014, Eq. 72), at directions between the two axes."""
    d_fn, lam_fn, extra, _, _ = CASES[name]
    m, w = _slope_quadrature(n_s=400, n_phi=2048)  # the max(0, ω·m) kink limits it: 2.4e-5 measured
    dm = d_fn(m, *axy, *extra)
    for theta, phi in ((0.4, 0.3), (1.0, 1.2), (1.3, 2.5), (1.45, 4.0)):
        om = _dir(theta, phi)
        area = float(jnp.sum(w * dm * jnp.maximum(m @ om, 0.0)))
        lam = float(lam_fn(om[None], *axy, *extra)[0])
        assert abs(area / np.cos(theta) - 1.0 - lam) < 5e-5 * (1.0 + lam), (theta, phi, lam)


@pytest.mark.parametrize("name", list(CASES))
def test_equal_roughnesses_give_the_isotropic_sibling(name):
    d_fn, lam_fn, extra, d_iso, lam_iso = CASES[name]
    rng = np.random.default_rng(0)
    v = rng.normal(size=(2000, 3))
    v[:, 2] = np.abs(v[:, 2])
    v = jnp.asarray(v / np.linalg.norm(v, axis=1, keepdims=True))
    for a in (0.05, 0.3, 0.9):
        # (1e-10: Beckmann's exponent reaches −560 at α = 0.05, where 1 ulp of it is 1e-13 of D)
        np.testing.assert_allclose(d_fn(v, a, a, *extra), d_iso(v[:, 2], a, *extra), rtol=1e-10)
        np.testing.assert_allclose(lam_fn(v, a, a, *extra), lam_iso(v[:, 2], a, *extra), rtol=1e-11, atol=1e-100)


def test_limits_and_finite_tangents():
    """Λ = 0 at normal incidence and +inf at the horizon; D = 0 below; values and roughness tangents finite at
    grazing half vectors."""
    normal, horizon = jnp.array([[0.0, 0.0, 1.0]]), jnp.array([[0.6, 0.8, 0.0]])
    grazing = jnp.array([[0.99999, 0.0, np.sqrt(1 - 0.99999**2)], [0.0, 1.0, 1e-100], [0.6, 0.8, -0.01]])
    for name, (d_fn, lam_fn, extra, _, _) in CASES.items():
        assert float(lam_fn(normal, 0.2, 0.4, *extra)[0]) == 0.0, name
        assert float(lam_fn(horizon, 0.2, 0.4, *extra)[0]) == np.inf, name
        assert float(d_fn(grazing[2:], 0.2, 0.4, *extra)[0]) == 0.0, name
        for fn, dirs in ((d_fn, grazing), (lam_fn, grazing[:2])):
            f = lambda a, b, fn=fn, dirs=dirs, extra=extra: fn(dirs, a, b, *extra)  # noqa: E731
            val, tan = jax.jvp(f, (0.2, 0.4), (1.0, 1.0))
            assert np.all(np.isfinite(np.asarray(val))) and np.all(np.isfinite(np.asarray(tan))), name
