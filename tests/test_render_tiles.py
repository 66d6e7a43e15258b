"""Pixels that cannot see geometry get the environment alone (brdffit.render.tiles): the classification never
leaves out a pixel whose footprint can see a sphere, and the image is the same, bit for bit, as shading every
pixel."""

from __future__ import annotations

import collections

import jax.numpy as jnp
import numpy as np

from brdffit.models import get_model
from brdffit.render import tiles, trace
from brdffit.render.camera import OrthographicCamera, PerspectiveCamera, coords_of
from brdffit.render.environment import studio
from brdffit.render.intersect import hit_distance
from brdffit.render.presets import key_light, sphere_camera, sphere_scene
from brdffit.render.scene import Plane, Scene, Sphere, from_model, lambert
from brdffit.render.trace import Renderer, Settings

W, H, TILE = 40, 32, 128


def _spheres_scene(surface):
    env = studio(64)
    # a large sphere, a small one off-centre and one that is only a few pixels across
    objects = [Sphere((0.0, 0.0, 0.0), 1.0, surface), Sphere((1.6, 0.9, -1.0), 0.35, surface),
               Sphere((-1.7, -1.1, 0.5), 0.04, surface)]
    return Scene(objects, [key_light(env)], env)


def _camera():
    return PerspectiveCamera.look_at((0.0, 0.0, 4.5), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 50.0, W / H)


def test_no_pixel_left_to_the_environment_can_see_a_sphere():
    scene = _spheres_scene(lambert())
    cam = _camera()
    order, n_seen = tiles.pixel_order(cam, scene.geometry, W, H, TILE)
    npix = W * H
    assert sorted(order.tolist()) == list(range(len(order))) and len(order) % TILE == 0
    left = order[n_seen * TILE:]
    left = left[left < npix]
    assert 0 < len(left) < npix
    # rays through every left-out pixel at a dense grid of jitters, its corners and edges included
    js = np.linspace(0.0, 1.0, 9, dtype=np.float32)
    hits = 0
    for jx in js:
        for jy in js:
            x, y = coords_of(jnp.asarray(left), W, H, (jx, jy))
            o, d = cam.ray(x, y)
            hits += int(np.sum(np.asarray(hit_distance(scene.geometry, o, d)) < np.inf))
    assert hits == 0
    # and the pixels kept are not far more than those that see a sphere, up to the last tile's rounding (the
    # test is tight: it does not keep everything)
    x, y = coords_of(jnp.arange(npix, dtype=jnp.uint32), W, H, (0.5, 0.5))
    o, d = cam.ray(x, y)
    centre_hits = int(np.sum(np.asarray(hit_distance(scene.geometry, o, d)) < np.inf))
    assert npix - len(left) <= 1.5 * centre_hits + TILE


def test_the_image_is_the_same_as_shading_every_pixel(monkeypatch):
    model = get_model("ggx")
    surface = from_model(model, dict(model.defaults(), alpha=0.15, kd=[0.2, 0.1, 0.05], ks=[0.6, 0.6, 0.6]))
    r = Renderer(_spheres_scene(surface), _camera(), W, H, Settings(tile=TILE))
    assert tiles.pixel_order(r.camera, r.scene.geometry, W, H, TILE) is not None
    img = r.render(8)
    monkeypatch.setattr(tiles, "pixel_order", lambda *a: None)  # every pixel shaded, raster order
    monkeypatch.setattr(trace, "_PASSES", collections.OrderedDict())  # compiled anew, not the pass above
    ref = Renderer(_spheres_scene(surface), _camera(), W, H, Settings(tile=TILE)).render(8)
    np.testing.assert_array_equal(img, ref)
    assert img.max() > 0


def test_scenes_where_it_is_not_known_in_advance_shade_every_pixel():
    env = studio(64)
    with_plane = Scene([Sphere((0.0, 1.0, 0.0), 1.0, lambert()), Plane((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), lambert())],
                       [key_light(env)], env)
    assert tiles.pixel_order(_camera(), with_plane.geometry, W, H, TILE) is None
    ortho = OrthographicCamera.look_at((0.0, 0.0, 4.5), (0.0, 0.0, 0.0), height=3.0, aspect=W / H)
    assert tiles.pixel_order(ortho, _spheres_scene(lambert()).geometry, W, H, TILE) is None
    inside = PerspectiveCamera.look_at((0.0, 0.0, 0.5), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0), 50.0, W / H)
    assert tiles.pixel_order(inside, _spheres_scene(lambert()).geometry, W, H, TILE) is None
    # the report's sphere at the report's size: about 40% of the pixels are left to the environment
    order, n_seen = tiles.pixel_order(sphere_camera(), sphere_scene(lambert()).geometry, 256, 256, 4096)
    assert 0.3 < 1 - n_seen * 4096 / 256**2 < 0.5
