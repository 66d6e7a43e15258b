"""Fresnel: Schlick vs exact, total internal reflection, conductor vs dielectric, closed-form checkpoints."""

import jax
import jax.numpy as jnp
import numpy as np

import brdffit  # noqa: F401
from brdffit.terms import fresnel

THETA = np.linspace(0.0, np.pi / 2, 2001)
COS = np.cos(THETA)


def test_schlick_close_to_exact_for_glass():
    """Schlick vs exact for η = 1.5. NOTE: they do NOT agree to 0.01 at every angle: the difference peaks at
    +0.0357 near θ = 85° (exact 0.613, Schlick 0.648) and −0.019 near 62°; it is < 0.01 for θ ≤ 47° and the
    cosine-weighted hemispherical average of |ΔF| is < 0.01."""
    exact = np.asarray(fresnel.dielectric(COS, 1.5))
    approx = np.asarray(fresnel.schlick_ior(1.5, COS))
    err = np.abs(exact - approx)
    assert err[THETA <= np.radians(47.0)].max() < 0.01
    assert 0.035 < err.max() < 0.036
    assert abs(np.degrees(THETA[np.argmax(err)]) - 84.5) < 1.0
    mean = np.trapezoid(err * 2 * COS * np.sin(THETA), THETA)
    assert mean < 0.01
    assert exact[0] == np.float64(0.04) or abs(exact[0] - 0.04) < 1e-15  # ((1.5 − 1)/(1.5 + 1))²
    assert abs(approx[0] - 0.04) < 1e-15 and abs(exact[-1] - 1.0) < 1e-12 and abs(approx[-1] - 1.0) < 1e-15


def test_dielectric_closed_form_checkpoints():
    eta = 1.5
    # Brewster angle: R_p = 0, so F = R_s/2
    tb = np.arctan(eta)
    tt = np.arcsin(np.sin(tb) / eta)
    rs = ((np.cos(tb) - eta * np.cos(tt)) / (np.cos(tb) + eta * np.cos(tt))) ** 2
    assert abs(float(fresnel.dielectric(np.cos(tb), eta)) - rs / 2) < 1e-14
    # Stokes / reciprocity of the interface: F(θi; η) = F(θt; 1/η) (same pair of angles from the other side)
    ti = np.linspace(0.0, 1.5, 50)
    tt = np.arcsin(np.sin(ti) / eta)
    np.testing.assert_allclose(fresnel.dielectric(np.cos(ti), eta), fresnel.dielectric(-np.cos(tt), eta), rtol=1e-12)
    np.testing.assert_allclose(fresnel.dielectric(np.cos(tt), 1 / eta), fresnel.dielectric(np.cos(ti), eta), rtol=1e-12)
    # η = 1: no interface
    np.testing.assert_allclose(fresnel.dielectric(COS[:-1], 1.0), 0.0, atol=1e-15)


def test_total_internal_reflection_leaving_glass():
    eta = 1.5
    crit = np.arcsin(1 / eta)
    t = np.linspace(0.0, np.pi / 2, 1000)
    # rays inside the glass hit the interface from below: cos_i < 0 -> relative index 1/η
    f = np.asarray(fresnel.dielectric(-np.cos(t), eta))
    past = t > crit + 1e-9
    assert np.all(f[past] == 1.0)
    assert np.all(f[t < crit - 1e-6] < 1.0)
    assert abs(f[0] - 0.04) < 1e-14  # normal incidence from inside = from outside
    # F rises continuously to 1 at the critical angle
    assert float(fresnel.dielectric(-np.cos(crit - 1e-7), eta)) > 0.99
    # the same through eta < 1 directly
    np.testing.assert_array_equal(np.asarray(fresnel.dielectric(np.cos(t), 1 / eta)), f)


def test_conductor_k0_equals_dielectric_and_f0():
    for eta in (1.2, 1.5, 2.5, 4.0):
        np.testing.assert_allclose(
            fresnel.conductor(COS, eta, 0.0), fresnel.dielectric(COS, eta), rtol=1e-12, atol=1e-15
        )
    eta = jnp.array([0.2, 0.9, 1.1])
    k = jnp.array([3.9, 2.4, 1.6])
    f = np.asarray(fresnel.conductor(COS[:, None], eta, k))
    assert f.shape == (COS.size, 3)
    np.testing.assert_allclose(f[0], fresnel.conductor_f0(eta, k), rtol=1e-13)
    np.testing.assert_allclose(f[-1], 1.0, atol=1e-12)
    assert np.all((f >= 0) & (f <= 1 + 1e-15))


def test_conductor_against_complex_fresnel_equations():
    """Direct complex evaluation of the Fresnel amplitudes (Born & Wolf §14.2) for a metal η + ik."""
    eta_c = 0.27 + 2.78j  # gold-ish at 600 nm
    c = COS[:-1]
    s2 = 1 - c**2
    ct = np.sqrt(1 - s2 / eta_c**2 + 0j)
    rs = (c - eta_c * ct) / (c + eta_c * ct)
    rp = (eta_c * c - ct) / (eta_c * c + ct)
    ref = 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)
    np.testing.assert_allclose(fresnel.conductor(c, eta_c.real, eta_c.imag), ref, rtol=1e-11)


def test_fresnel_jvp_finite():
    c = jnp.asarray(np.concatenate([COS, -COS]))
    for f in (lambda e: fresnel.dielectric(c, e), lambda e: fresnel.conductor(jnp.abs(c), e, 0.5 * e)):
        for e in (1.0, 1.5, 3.0):
            v, t = jax.jvp(f, (e,), (1.0,))
            assert np.all(np.isfinite(v)) and np.all(np.isfinite(t))
    v, t = jax.jvp(lambda f0: fresnel.schlick(f0, c), (0.04,), (1.0,))
    assert np.all(np.isfinite(t))
