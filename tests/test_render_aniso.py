"""Anisotropic surfaces in the tracer: the sphere's tangent frame, anisotropic GGX VNDF sampling, and a brushed
sphere whose highlight stretches across its tangent (docs/rendering.md, "Anisotropic surfaces")."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from brdffit.render import sampling as smp
from brdffit.render import vec
from brdffit.render.vec import V


def _v(a):
    return V(*(jnp.asarray(a[..., i], jnp.float32) for i in range(3)))


def _np(v):
    return np.stack([np.asarray(v.x), np.asarray(v.y), np.asarray(v.z)], -1)


def test_tangent_frame_is_orthonormal_right_handed_and_along_the_latitudes():
    rng = np.random.default_rng(0)
    n = rng.normal(size=(2000, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    n[:2] = [[0, 1, 0], [0, -1, 0]]  # the poles: Duff's frame takes over
    t, b, nn = (_np(x) for x in vec.tangent_frame(_v(n)))
    for a, c in ((t, t), (b, b)):
        np.testing.assert_allclose(np.sum(a * c, -1), 1.0, atol=1e-5)
    for a, c in ((t, b), (t, nn), (b, nn)):
        np.testing.assert_allclose(np.sum(a * c, -1), 0.0, atol=1e-5)
    np.testing.assert_allclose(np.cross(t, b), nn, atol=1e-5)
    np.testing.assert_allclose(t[2:, 1], 0.0, atol=1e-6)  # horizontal: perpendicular to the up axis y
    np.testing.assert_allclose(_np(vec.tangent_frame(_v(np.array([0.0, 0.0, 1.0]))) [0]), [1, 0, 0], atol=1e-7)


def test_anisotropic_ggx_terms_reduce_to_the_isotropic_ones():
    rng = np.random.default_rng(1)
    w = rng.normal(size=(500, 3))
    w[:, 2] = np.abs(w[:, 2])
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    h = _v(w)
    np.testing.assert_allclose(np.asarray(smp.ggx_d(h, 0.3, 0.3)), np.asarray(smp.ggx_d(h, 0.3)), rtol=2e-5)
    np.testing.assert_allclose(np.asarray(smp.ggx_g1(h, 0.3, 0.3)), np.asarray(smp.ggx_g1(h, 0.3)), rtol=2e-5)


def test_anisotropic_vndf_samples_follow_their_pdf():
    """E over the sampler's directions of g(wi) equals ∫ g pdf dω (uniform-hemisphere quadrature), for g that
    see the anisotropy (wi_x², wi_y²); the density integrates to 1 with the part sent below the horizon."""
    rng = np.random.default_rng(2)
    ax, ay = np.float32(0.08), np.float32(0.45)
    wo = V(jnp.float32(0.4), jnp.float32(0.3), jnp.float32(np.sqrt(0.75)))
    u = jnp.asarray(rng.random((2, 400000)), jnp.float32)
    s = _np(smp.sample_ggx_vndf(wo, ax, u[0], u[1], ay))
    up = s[:, 2] > 0
    z = np.asarray(u[0])
    phi = 2 * np.pi * np.asarray(u[1])
    r = np.sqrt(1 - z * z)
    q = np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)
    pdf = np.asarray(smp.pdf_ggx_vndf(_v(q), wo, ax, ay), np.float64)
    assert abs(pdf.mean() * 2 * np.pi + (~up).mean() - 1.0) < 0.02
    for g in (lambda d: d[:, 0] ** 2, lambda d: d[:, 1] ** 2):
        want = np.mean(g(q) * pdf) * 2 * np.pi
        got = np.sum(g(s)[up]) / len(s)
        assert abs(got - want) < 0.03 * want, (got, want)


def test_a_brushed_sphere_highlight_stretches_across_the_tangent():
    """ggx-aniso with αx 0.05 (along the horizontal tangent) and αy 0.4 under a point light: the highlight is
    long vertically and short horizontally; the same BRDF rotated (αx 0.4, αy 0.05) turns it by 90°."""
    from brdffit.models import get_model
    from brdffit.render.presets import sphere_camera, sphere_scene
    from brdffit.render.scene import from_model
    from brdffit.render.trace import Renderer

    def extents(ax, ay):
        p = {"kd": [0, 0, 0], "ks": [1, 1, 1], "alpha_x": ax, "alpha_y": ay, "f0": 0.9}
        surface = from_model(get_model("ggx-aniso"), p)
        assert surface.anisotropic and surface.lobe_alphas == (ax, ay)
        img = np.asarray(Renderer(sphere_scene(surface, "point"), sphere_camera(), 64, 64).render(4)).mean(-1)
        bright = img > 0.25 * img.max()
        rows, cols = np.nonzero(bright)
        return rows.max() - rows.min() + 1, cols.max() - cols.min() + 1

    tall, narrow = extents(0.05, 0.4)
    assert tall > 3 * narrow, (tall, narrow)
    short, wide = extents(0.4, 0.05)
    assert wide > 3 * short, (short, wide)
