"""Tiles of a render pass, and the pixels that cannot see geometry left to the environment (docs/rendering.md,
"Shading": the compiled pass).

A pass shades `tile` pixels at a time (a loop over tiles, vmapped over a tile's pixels), so that the shading
program's intermediate arrays stay in cache. Under `vmap` every pixel of a tile runs the whole shading program
— lights, shadow rays, the environment samples, the BRDF — whether or not its eye ray hits anything, and a
sphere on a background leaves about 40% of the image to the environment. Where the scene is made of spheres
seen by a pinhole camera, which pixels can see geometry is known exactly in advance (`pixel_order`): a ray
through the pixel's footprint (any jitter) hits sphere i only if its angle to the direction of the sphere's
centre is at most the sphere's angular radius asin(r/‖c − e‖). The footprint's rays lie within the angle from
its centre ray to its farthest corner (the rays within a given angle of a direction meet the image plane in a
convex conic, so the largest angle over the pixel's square is at a corner), so a pixel whose centre ray is
farther than that angular radius plus that half-width from every sphere cannot see one. Such pixels are put
last and their tiles are given the environment's radiance alone, the value `Renderer._shade` gives a missed eye
ray: the image is the same, the background costs an environment lookup per sample instead of a shading.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.render.camera import PerspectiveCamera, coords_of
from brdffit.render.vec import V

#: angular safety margin (radians) on top of the float32 rounding of the eye rays' directions
MARGIN = 1e-5


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles between unit vectors (rows of a and b, broadcast), robust near 0 (atan2 of |a × b| and a · b)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def pixel_order(camera, geometry, width: int, height: int, tile: int) -> tuple[np.ndarray, int] | None:
    """(order, n_seen): a permutation of the pixel indices padded to whole tiles (length ⌈pixels / tile⌉ ·
    tile, the padding indices last) that puts the pixels which may see a sphere first, and the number of tiles
    that hold any of them; the tiles after those see only the environment. None where that is not known in
    advance (planes or triangles in the scene, another camera) or no whole tile is left to the environment."""
    if (not isinstance(camera, PerspectiveCamera) or len(geometry.plane_surface) or len(geometry.tri_surface)
            or not len(geometry.sphere_radius)):
        return None
    npix = width * height
    n_tiles = -(-npix // tile)
    idx = np.arange(npix, dtype=np.uint32)
    rays = lambda jx, jy: np.asarray(camera.ray(*coords_of(idx, width, height, (jx, jy)))[1].array(),  # noqa: E731
                                     np.float64)
    d = rays(np.float32(0.5), np.float32(0.5))
    half = np.max([_angles(d, rays(np.float32(jx), np.float32(jy))) for jx in (0.0, 1.0) for jy in (0.0, 1.0)], 0)
    eye = np.asarray(camera.eye, np.float64)
    may = np.zeros(npix, bool)
    for c, r in zip(np.asarray(geometry.sphere_center, np.float64), np.asarray(geometry.sphere_radius, np.float64),
                    strict=True):
        dist = np.linalg.norm(c - eye)
        if dist <= r * (1.0 + 1e-6):  # the eye inside (or on) a sphere: every pixel sees it
            return None
        may |= _angles(d, (c - eye) / dist) <= np.arcsin(r / dist) + half + MARGIN
    n_seen = -(-int(may.sum()) // tile)
    if n_seen == n_tiles:
        return None
    order = np.concatenate([np.flatnonzero(may), np.flatnonzero(~may), np.arange(npix, n_tiles * tile)])
    return order.astype(np.uint32), n_seen


def summed_pass(eye, shade, background, start, n: int, npix: int, tile: int, order):
    """Samples start … start + n − 1 of every pixel, summed: (npix, 3) float32. eye(pix, s) → rays (pixel
    keys, sample index, o, d) of a tile's pixels; shade(*rays) and background(*rays) → their radiance (V);
    order: `pixel_order` (None: raster order, every tile shaded). Each tile's sums are written at its pixels."""
    n_tiles = -(-npix // tile)
    perm, n_seen = (np.arange(n_tiles * tile, dtype=np.uint32), n_tiles) if order is None else order
    perm = jnp.asarray(perm)
    zero = jnp.zeros(tile, jnp.float32)

    def tiles(radiance):
        def tile_body(t, out):
            pix = jax.lax.dynamic_slice(perm, (t * tile,), (tile,))
            acc = jax.lax.fori_loop(0, n, lambda i, acc: acc + radiance(*eye(pix, (start + i).astype(jnp.uint32))),
                                    V(zero, zero, zero))
            return out.at[pix].set(acc.array())

        return tile_body

    out = jax.lax.fori_loop(0, n_seen, tiles(shade), jnp.zeros((n_tiles * tile, 3), jnp.float32))
    out = jax.lax.fori_loop(n_seen, n_tiles, tiles(background), out)
    return out[:npix]
