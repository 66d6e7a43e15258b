"""Environment maps: the lat-long lookup against Mitsuba 3's `envmap`, the light-sampling density, reading users'
.hdr / .exr maps, and a sphere under a map rendered by both renderers."""

import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.errors import BrdffitError
from brdffit.render import environment as envs
from brdffit.render.vec import V


def _bumpy(d):
    """A smooth sky with two bright spots (a test map)."""
    sun = np.array([-0.5, 0.6, 0.6]) / np.linalg.norm([-0.5, 0.6, 0.6])
    rim = np.array([0.3, 0.4, -0.87]) / np.linalg.norm([0.3, 0.4, -0.87])
    base = 0.05 + np.clip(d[..., 1], 0, 1)[..., None] * np.array([0.2, 0.3, 0.6])
    spots = 30 * np.exp(-((d - sun) ** 2).sum(-1) / 0.004)[..., None] * np.array([1.0, 0.9, 0.8])
    spots += 8 * np.exp(-((d - rim) ** 2).sum(-1) / 0.02)[..., None]
    return base + spots


def _sphere_dirs(n, seed):
    rng = np.random.default_rng(seed)
    z = rng.uniform(-1, 1, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    s = np.sqrt(1 - z * z)
    return np.stack([s * np.cos(ph), z, s * np.sin(ph)], -1).astype(np.float32)


def test_map_vertices_are_looked_up_exactly():
    env = envs.from_function(_bumpy, 32)
    d = envs.directions(32)[1:-1]  # every vertex off the poles
    got = np.asarray(env.radiance_array(jnp.asarray(d, jnp.float32)))
    np.testing.assert_allclose(got, env.image[1:-1], rtol=2e-4, atol=1e-6)


@pytest.mark.parametrize("rotation", [0.0, 70.0])
def test_lookup_equals_mitsubas_envmap(rotation):
    mi = pytest.importorskip("mitsuba", reason="mitsuba 3 is not importable: Mitsuba envmap comparison skipped")
    mi.set_variant("scalar_rgb")
    env = envs.Environment(envs.from_function(_bumpy, 24).image, rotation_deg=rotation)
    em = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(np.array(env.image)),
                       "to_world": mi.ScalarTransform4f().rotate([0, 1, 0], rotation)})
    d = _sphere_dirs(300, 1)
    d = d[np.abs(d[:, 1]) < 0.995]  # Mitsuba's lookup at the poles depends on φ (degenerate)
    theirs = []
    for v in d:
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*(-v.astype(np.float64)))
        e = em.eval(si)
        theirs.append([e[0], e[1], e[2]])
    ours = np.asarray(env.radiance_array(jnp.asarray(d)))
    np.testing.assert_allclose(ours, np.array(theirs), rtol=2e-3, atol=1e-4)


def test_light_sampling_density_is_normalised_and_matches_the_samples():
    env = envs.Environment(envs.from_function(_bumpy, 64).image, rotation_deg=30.0)
    rng = np.random.default_rng(0)
    # ∫ p dω = 1 (uniform directions), p > 0 where the radiance is
    d = _sphere_dirs(400_000, 2)
    p = np.asarray(env.light_pdf(V.of(jnp.asarray(d))))
    assert abs(p.mean() * 4 * np.pi - 1.0) < 0.01
    assert np.all(p > 0)
    # E_p[L/p] = ∫ L dω (the unbiased light estimator), against uniform-direction quadrature
    u = jnp.asarray(rng.random((2, 400_000)), jnp.float32)
    w = env.sample_light(u[0], u[1])
    L = np.asarray(env.radiance(w).array(), np.float64)
    pw = np.asarray(env.light_pdf(w), np.float64)
    est = (L / pw[:, None]).mean(0)
    ref = np.asarray(env.radiance_array(jnp.asarray(d)), np.float64).mean(0) * 4 * np.pi
    np.testing.assert_allclose(est, ref, rtol=0.01)
    # the samples follow the density: the bright spot's share of samples equals its share of ∫ p
    sun = np.array([-0.5, 0.6, 0.6]) / np.linalg.norm([-0.5, 0.6, 0.6])
    sun = np.array([np.cos(np.radians(30)) * sun[0] + np.sin(np.radians(30)) * sun[2], sun[1],
                    -np.sin(np.radians(30)) * sun[0] + np.cos(np.radians(30)) * sun[2]])
    near = lambda x: (x @ sun) > np.cos(np.radians(8))  # noqa: E731
    ws = np.stack([np.asarray(c) for c in w], -1)
    share_samples = near(ws).mean()
    share_density = (p * near(d)).mean() * 4 * np.pi
    assert share_samples > 0.1  # the spot is a small part of the sphere but a large part of the light
    assert abs(share_samples / share_density - 1) < 0.02


def test_a_constant_map_is_the_furnace():
    env = envs.constant(0.7)
    assert env.is_constant and not env.samples_light
    d = jnp.asarray(_sphere_dirs(100, 3))
    np.testing.assert_array_equal(np.asarray(env.radiance_array(d)), 0.7 * np.ones((100, 3), np.float32))


@pytest.mark.parametrize("suffix", [".hdr", ".exr"])
def test_maps_are_read_from_hdr_and_exr_files(tmp_path, suffix):
    import OpenImageIO as oiio

    img = envs.from_function(_bumpy, 16).image
    path = tmp_path / f"sky{suffix}"
    assert oiio.ImageBuf(np.ascontiguousarray(img)).write(str(path))
    env = envs.from_file(path, rotation_deg=15.0, scale=2.0)
    # Radiance RGBE keeps 8 mantissa bits of the largest channel per pixel
    tol = 2e-2 if suffix == ".hdr" else 1e-6
    big = img > 0.1 * img.max(-1, keepdims=True)
    np.testing.assert_allclose(env.image[big], 2.0 * img[big], rtol=tol)
    assert env.rotation_deg == 15.0 and env.name == path.name


def test_bad_map_files_are_one_line_errors(tmp_path):
    with pytest.raises(BrdffitError, match="no such image file"):
        envs.from_file(tmp_path / "missing.hdr")
    junk = tmp_path / "junk.hdr"
    junk.write_text("not an image\n")
    with pytest.raises(BrdffitError, match="junk.hdr: cannot read"):
        envs.from_file(junk)
    import OpenImageIO as oiio

    square = tmp_path / "square.exr"
    oiio.ImageBuf(np.ones((8, 8, 3), np.float32)).write(str(square))
    with pytest.raises(BrdffitError, match="twice as wide as high"):
        envs.from_file(square)
    with pytest.raises(BrdffitError, match="finite and ≥ 0"):
        envs.Environment(-np.ones((4, 8, 3), np.float32))


@pytest.mark.parametrize("bsdf", ["roughconductor", "diffuse"])
def test_sphere_under_a_map_agrees_with_mitsuba(bsdf):
    """A sphere under the test map and a point light, brdffit converged vs Mitsuba 3 `direct` (MIS of BSDF and
    emitter samples) at 1024 spp: a rough conductor, and a Lambertian one, whose environment light brdffit takes
    from the irradiance control variate (`Settings.env_control_variate`) — the means over the sphere agree to
    1%, and the difference image has no structure (its low-pass residual is within the noise)."""
    mi = pytest.importorskip("mitsuba", reason="mitsuba 3 is not importable: Mitsuba render comparison skipped")
    mi.set_variant("scalar_rgb")
    from brdffit.models.microfacet import make_microfacet
    from brdffit.render.compare import sphere_mask
    from brdffit.render.presets import sphere_camera
    from brdffit.render.progressive import render_converged
    from brdffit.render.scene import PointLight, Scene, Sphere, from_model
    from brdffit.render.trace import Renderer, Settings

    size, eta, k, alpha, kd = 48, (0.2, 0.45, 1.5), (3.6, 2.4, 1.9), 0.25, (0.7, 0.5, 0.3)
    env = envs.from_function(_bumpy, 64)
    if bsdf == "roughconductor":
        model = make_microfacet("ggx", "smith-separable", "conductor", name="env-test-ggx-conductor")
        surface = from_model(model, {"alpha": alpha, "eta": list(eta), "k": list(k), "ks": [1.0, 1.0, 1.0]})
        theirs_bsdf = {"type": "roughconductor", "distribution": "ggx", "alpha": alpha, "sample_visible": True,
                       "eta": {"type": "rgb", "value": list(eta)}, "k": {"type": "rgb", "value": list(k)}}
    else:
        surface = from_model("lambert", {"kd": list(kd)})
        theirs_bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(kd)}}
    light = PointLight((-3.0, 4.0, 5.0), (60.0, 60.0, 60.0))
    scene = Scene([Sphere((0.0, 0.0, 0.0), 1.0, surface)], [light], env, show_environment=False)
    mask = sphere_mask(size)
    # the Lambertian sphere through the irradiance control variate (its environment term is then exact)
    renderer = Renderer(scene, sphere_camera(), size, size, Settings(env_control_variate=bsdf == "diffuse"))
    assert renderer.env_cv == (bsdf == "diffuse")
    ours, info = render_converged(renderer, 0.003, mask=mask)
    ms = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct"},
        "sensor": {
            "type": "perspective", "fov": 30.0, "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4.5], target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
        },
        "sphere": {"type": "sphere", "bsdf": theirs_bsdf},
        "light": {"type": "point", "position": list(light.position),
                  "intensity": {"type": "rgb", "value": list(light.intensity)}},
        "env": {"type": "envmap", "bitmap": mi.Bitmap(np.array(env.image))},
    })
    theirs = np.array(mi.render(ms, spp=1024), np.float64)[..., :3]
    theirs[~mask] = 0.0  # Mitsuba shows the map behind the sphere; compare the sphere's pixels
    inner = mask & np.roll(mask, 1, 0) & np.roll(mask, -1, 0) & np.roll(mask, 1, 1) & np.roll(mask, -1, 1)
    a, b = ours[inner].astype(np.float64), theirs[inner]
    assert abs(a.mean() / b.mean() - 1) < 0.01, (a.mean(), b.mean(), info)
    # no structure: 4×4 block means of the difference are as small as the noise allows
    diff = (ours - theirs).mean(-1) * inner
    blocks = diff.reshape(size // 4, 4, size // 4, 4).sum((1, 3)) / np.maximum(
        inner.reshape(size // 4, 4, size // 4, 4).sum((1, 3)), 1)
    level = b.mean()
    assert np.abs(blocks).max() < 0.06 * level, np.abs(blocks).max() / level


# ------------------------------------------------------------------ irradiance and the control variate


def _vertex_sum(img, normals):
    """E(n) by the plain sum over the map's vertices (what `irradiance_grid` computes by FFT)."""
    H, W = img.shape[:2]
    d = envs.directions(H).reshape(-1, 3)
    from brdffit.render import procedural

    lw = (np.asarray(img, np.float64) * procedural.solid_angles(H)[:, :W, None]).reshape(-1, 3)
    return np.maximum(normals @ d.T, 0.0) @ lw


def test_irradiance_of_constant_and_linear_maps():
    """E(n) = ∫ L max(0, n·ω) dω: π L for a constant map (exactly, and to 3e-5 by the vertex quadrature of a
    256-row map); π + (2π/3) n_y for L = 1 + ω_y (to 5e-4 on a 64-row map, through the table's lookup)."""
    n = _sphere_dirs(500, 4)
    const = envs.constant(0.7)
    np.testing.assert_allclose(np.asarray(const.irradiance(V.of(jnp.asarray(n))).array()), 0.7 * np.pi, rtol=1e-6)
    grid = envs.irradiance_grid(np.ones((256, 512, 3)), 9)
    np.testing.assert_allclose(grid, np.pi, rtol=3e-5)
    lin = envs.from_function(lambda d: (1.0 + d[..., 1:2]) * np.ones(3), 64)
    got = np.asarray(lin.irradiance(V.of(jnp.asarray(n))).array())
    want = np.pi + 2.0 * np.pi / 3.0 * n[:, 1].astype(np.float64)
    np.testing.assert_allclose(got, np.stack([want] * 3, -1), rtol=5e-4)


def test_irradiance_grid_is_the_vertex_sum_and_its_lookup_is_close():
    """The FFT correlation of `irradiance_grid` equals the plain vertex sum at the grid's normals (to 1e-12), and
    the bilinear lookup of the table is within 1e-3 of the vertex sum at random normals (the built-in studio,
    whose soft boxes make E(n) the least smooth of the maps here)."""
    env = envs.from_function(_bumpy, 32)
    rows = 7
    grid = envs.irradiance_grid(env.image, rows)
    t = np.arange(rows) * np.pi / (rows - 1)
    p = 2.0 * np.pi * (np.arange(env.width) + 0.5) / env.width
    nrm = np.stack(np.broadcast_arrays(np.sin(p) * np.sin(t)[:, None], np.cos(t)[:, None],
                                       -np.cos(p) * np.sin(t)[:, None]), -1)
    np.testing.assert_allclose(grid, _vertex_sum(env.image, nrm.reshape(-1, 3)).reshape(grid.shape), rtol=1e-12)
    studio = envs.studio()
    n = _sphere_dirs(300, 5)
    got = np.asarray(studio.irradiance(V.of(jnp.asarray(n))).array())
    np.testing.assert_allclose(got, _vertex_sum(studio.image, n.astype(np.float64)), rtol=1e-3)


def test_irradiance_turns_with_the_map():
    """A map turned by 70° about +y gives at R n the irradiance the unturned map gives at n."""
    a, b = envs.Environment(_bumpy(envs.directions(32)), 0.0), envs.Environment(_bumpy(envs.directions(32)), 70.0)
    n = _sphere_dirs(200, 6)
    c, s = np.cos(np.radians(70.0)), np.sin(np.radians(70.0))
    rn = np.stack([c * n[:, 0] + s * n[:, 2], n[:, 1], -s * n[:, 0] + c * n[:, 2]], -1).astype(np.float32)
    np.testing.assert_allclose(np.asarray(b.irradiance(V.of(jnp.asarray(rn))).array()),
                               np.asarray(a.irradiance(V.of(jnp.asarray(n))).array()), rtol=2e-5, atol=1e-6)


def _sphere_render(surface, cv: bool, spp: int, size: int = 32):
    from brdffit.render.compare import sphere_mask
    from brdffit.render.presets import sphere_camera
    from brdffit.render.progressive import render_converged
    from brdffit.render.scene import PointLight, Scene, Sphere
    from brdffit.render.trace import Renderer, Settings

    scene = Scene([Sphere((0.0, 0.0, 0.0), 1.0, surface)], [PointLight((-3.0, 4.0, 5.0), (60.0, 60.0, 60.0))],
                  envs.from_function(_bumpy, 64), show_environment=False)
    r = Renderer(scene, sphere_camera(), size, size, Settings(env_control_variate=cv))
    assert r.env_cv == cv
    mask = sphere_mask(size)
    img, info = render_converged(r, 0.0, min_spp=spp, max_spp=spp, mask=mask)  # exactly spp samples
    return img[mask].astype(np.float64), info


def test_control_variate_is_unbiased_and_takes_out_the_diffuse_noise():
    """The irradiance control variate (`brdffit.render.control_variate`) on a diffuse-dominated GGX sphere (its
    c/π is not f: the lobe is left to the samples): the same mean with and without it (within 3 of their
    estimated standard errors), and at equal samples ≥ 2× lower estimated noise with it. (The Lambertian case,
    where it leaves no environment noise, is compared with Mitsuba above.)"""
    from brdffit.render.scene import from_model

    surface = from_model("ggx", {"kd": [0.6, 0.5, 0.4], "ks": [0.15, 0.15, 0.15], "alpha": 0.3, "f0": 0.04})
    (a, ia), (b, ib) = _sphere_render(surface, False, 128), _sphere_render(surface, True, 128)
    se = np.hypot(ia["noise"] * a.mean(), ib["noise"] * b.mean())
    assert abs(a.mean() - b.mean()) < 3.0 * se, (a.mean(), b.mean(), se)
    assert 2.0 * ib["noise"] <= ia["noise"], (ia, ib)


def test_control_variate_only_where_it_is_exact():
    """Only a lone sphere has an unoccluded hemisphere at every hit seen from outside: asked for, the glass-metal
    scene and a sphere over a plane render without it; it is off by default."""
    from brdffit.render.presets import glass_metal_scene, sphere_camera, sphere_scene
    from brdffit.render.scene import Plane, Scene, Sphere, from_model
    from brdffit.render.trace import Renderer, Settings

    lam = from_model("lambert", {"kd": [0.5, 0.5, 0.5]})
    cam, on = sphere_camera(), Settings(env_control_variate=True)
    assert Renderer(sphere_scene(lam, "studio"), cam, 8, settings=on).env_cv
    assert not Renderer(sphere_scene(lam, "studio"), cam, 8).env_cv  # the default
    assert not Renderer(sphere_scene(lam, "point"), cam, 8, settings=on).env_cv  # no environment
    assert not Renderer(glass_metal_scene("studio"), cam, 8, settings=on).env_cv
    env = envs.studio()
    two = Scene([Sphere((0.0, 0.0, 0.0), 1.0, lam), Plane((0.0, -1.0, 0.0), (0.0, 1.0, 0.0), lam)], [], env)
    assert not Renderer(two, cam, 8, settings=on).env_cv
