"""Ray–primitive intersection (sphere, plane, watertight triangle), the closest hit over a scene, and the
robust spawn-point offset for secondary rays.

Every function here works on ONE ray (o, d: `V` vectors of scalars) against the primitives of the scene
(a Python loop over the few spheres and planes, vectorised over triangles); the tracer `jax.vmap`s them over
rays (pixels, samples). A miss is t = +inf. Array front-ends (`intersect_*`, (3,) and (K, 3) arrays) are
provided for tests and other callers.
Rays are P(t) = o + t d with |d| = 1 (Shirley & Marschner, *Fundamentals of CG*, §4.4).

Precision (float32):
- Sphere: the quadratic is solved in the form of Haines et al., "Precision Improvements for Ray/Sphere
  Intersection" (Ray Tracing Gems, 2019, ch. 7): the discriminant is r² − |f − (f·d) d|² (no catastrophic
  cancellation for distant spheres) and the roots are q and c/q with q = b + sign(b)√Δ.
- Triangle: the watertight test of Woop, Benthin & Wald, "Watertight Ray/Triangle Intersection" (JCGT 2(1),
  2013): the ray is made the +z axis by a permutation and a shear, the three 2D edge functions are evaluated
  on the sheared vertices (re-evaluated in float64 where one is exactly 0, as the paper does), so a ray
  through a shared edge or vertex can never miss both triangles. On an exactly-zero edge function the
  hit is given to exactly one of the triangles sharing that edge by a "top-left" tie-break on the edge's
  direction in the ray's 2D frame (the rasterisation fill convention), so no pixel is counted twice either.
- Hit points are re-derived from the primitive (projected back onto the sphere, onto the plane, or from
  barycentrics) and secondary rays start at `offset_ray(p, n)` — Wächter & Binder, "A Fast and Robust
  Method for Avoiding Self-Intersection" (Ray Tracing Gems, 2019, ch. 6): the point is moved along the
  geometric normal by a fixed number of ULPs of each coordinate (so the offset scales with |p|), or by a
  small absolute amount near the origin. Secondary rays then use t_min = 0.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.render import vec
from brdffit.render.vec import V

F32 = jnp.float32
INF = float("inf")

# Wächter & Binder 2019, Listing 6-1.
_ORIGIN = 1.0 / 32.0
_FLOAT_SCALE = 1.0 / 65536.0
_INT_SCALE = 256.0


def offset_ray(p, n):
    """Spawn point for a ray leaving a surface at p (float32) on the side of the geometric normal n:
    each coordinate moves by int(256·n_i) ULPs away from the surface (|p_i| ≥ 1/32), or by n_i/65536 when
    the coordinate is near zero (Wächter & Binder 2019, ch. 6, Listing 6-1). Elementwise: p and n are
    arrays of the same shape ((..., 3) vectors, or single components)."""
    p = jnp.asarray(p, F32)
    n = jnp.asarray(n, F32)
    of_i = (_INT_SCALE * n).astype(jnp.int32)
    p_bits = jax.lax.bitcast_convert_type(p, jnp.int32)
    p_i = jax.lax.bitcast_convert_type(p_bits + jnp.where(p < 0, -of_i, of_i), F32)
    return jnp.where(jnp.abs(p) < _ORIGIN, p + _FLOAT_SCALE * n, p_i)


def offset_v(p: V, n: V) -> V:
    return V(offset_ray(p.x, n.x), offset_ray(p.y, n.y), offset_ray(p.z, n.z))


def _inf_like(t):
    return jnp.full(jnp.shape(t), INF, F32)


# ---------------------------------------------------------------- spheres


def sphere_t(o: V, d: V, c: V, r, t_min=0.0):
    """Distance to a sphere (center c, radius r) along a ray with unit d; +inf on a miss. The nearest root
    greater than t_min, so a ray starting inside hits the far side.
    Haines et al. 2019 (RTG ch. 7, Eq. 7.14–7.16 with a = d·d = 1): f = o − c, b = −f·d,
    Δ = r² − |f + b d|², c' = |f|² − r², q = b + sign(b)√Δ, roots c'/q and q."""
    f = o - c
    b = -vec.dot(f, d)
    l = f + d * b
    r2 = r * r
    disc = r2 - vec.dot(l, l)
    cc = vec.dot(f, f) - r2
    q = b + jnp.where(b >= 0, F32(1.0), F32(-1.0)) * jnp.sqrt(jnp.maximum(disc, 0.0))
    ta = cc / q
    t0 = jnp.minimum(ta, q)
    t1 = jnp.maximum(ta, q)
    t = jnp.where(t0 > t_min, t0, jnp.where(t1 > t_min, t1, INF))
    return jnp.where((disc >= 0) & jnp.isfinite(t), t, INF)


def intersect_spheres(o, d, centers, radii, t_min=0.0):
    """Array front-end: one ray (o, d: (3,)) against spheres (centers (S, 3), radii (S,)) -> t (S,)."""
    o, d = V.of(jnp.asarray(o, F32)), V.of(jnp.asarray(d, F32))
    c = V.of(jnp.asarray(centers, F32))
    return sphere_t(o, d, c, jnp.asarray(radii, F32), t_min)


# ---------------------------------------------------------------- planes


def plane_t(o: V, d: V, p0: V, n: V, t_min=0.0):
    """Distance to the infinite plane through p0 with unit normal n: t = (p0 − o)·n / (d·n)."""
    denom = vec.dot(n, d)
    t = vec.dot(p0 - o, n) / jnp.where(denom != 0, denom, 1.0)
    return jnp.where((denom != 0) & (t > t_min) & jnp.isfinite(t), t, INF)


def intersect_planes(o, d, points, normals, t_min=0.0):
    """Array front-end: one ray against planes (points (P, 3), unit normals (P, 3)) -> t (P,)."""
    o, d = V.of(jnp.asarray(o, F32)), V.of(jnp.asarray(d, F32))
    return plane_t(o, d, V.of(jnp.asarray(points, F32)), V.of(jnp.asarray(normals, F32)), t_min)


# ---------------------------------------------------------------- triangles


def _owned(ex, ey):
    """Top-left tie-break: an edge with 2D direction (ex, ey) (for a counter-clockwise triangle) owns the
    points exactly on it iff it points 'up' (ey > 0) or is horizontal pointing left. For two triangles
    that share an edge the directions are opposite, so exactly one of them owns it."""
    return (ey > 0) | ((ey == 0) & (ex < 0))


def _pick(v: V, k):
    return jnp.where(k == 0, v.x, jnp.where(k == 1, v.y, v.z))


def triangles_t(o: V, d: V, v0: V, v1: V, v2: V, t_min=0.0):
    """Watertight ray/triangle test (Woop, Benthin & Wald 2013, Listing 1) against T triangles whose
    vertex components are (T,) arrays. Returns (t (T,), b0, b1, b2 (T,) barycentric weights of v0, v1, v2);
    t = +inf on a miss. Both faces are hit (no culling)."""
    ax_, ay_, az_ = jnp.abs(d.x), jnp.abs(d.y), jnp.abs(d.z)
    kz = jnp.where((ax_ >= ay_) & (ax_ >= az_), 0, jnp.where(ay_ >= az_, 1, 2))
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    dz = _pick(d, kz)
    # swap kx and ky if dz is negative, to preserve the winding direction of triangles
    kx, ky = jnp.where(dz < 0, ky, kx), jnp.where(dz < 0, kx, ky)
    sx = _pick(d, kx) / dz
    sy = _pick(d, ky) / dz
    sz = 1.0 / dz

    def project(vert: V):
        a = vert - o
        az = _pick(a, kz)
        return _pick(a, kx) - sx * az, _pick(a, ky) - sy * az, az

    ax, ay, az = project(v0)
    bx, by, bz = project(v1)
    cx, cy, cz = project(v2)
    u = cx * by - cy * bx
    v = ax * cy - ay * cx
    w = bx * ay - by * ax
    # float64 re-evaluation where an edge function is exactly zero (WBW 2013 §3: products of two float32
    # values are exact in float64)
    f64 = jnp.float64 if jax.config.jax_enable_x64 else F32
    zero = (u == 0) | (v == 0) | (w == 0)
    u = jnp.where(zero, cx.astype(f64) * by - cy.astype(f64) * bx, u)
    v = jnp.where(zero, ax.astype(f64) * cy - ay.astype(f64) * cx, v)
    w = jnp.where(zero, bx.astype(f64) * ay - by.astype(f64) * ax, w)
    det = u + v + w
    s = jnp.where(det < 0, F32(-1.0), F32(1.0))
    # edges opposite v0, v1, v2, directed as in a counter-clockwise projection
    own_u = _owned(s * (cx - bx), s * (cy - by))
    own_v = _owned(s * (ax - cx), s * (ay - cy))
    own_w = _owned(s * (bx - ax), s * (by - ay))
    inside = (
        ((s * u > 0) | ((u == 0) & own_u))
        & ((s * v > 0) | ((v == 0) & own_v))
        & ((s * w > 0) | ((w == 0) & own_w))
        & (det != 0)
    )
    u, v, w, det = (x.astype(F32) for x in (u, v, w, det))
    inv = 1.0 / jnp.where(det != 0, det, 1.0)
    t = (u * (sz * az) + v * (sz * bz) + w * (sz * cz)) * inv
    hit = inside & (t > t_min) & jnp.isfinite(t)
    return jnp.where(hit, t, INF), u * inv, v * inv, w * inv


def intersect_triangles(o, d, v0, v1, v2, t_min=0.0):
    """Array front-end: one ray (o, d: (3,)) against triangles (v0, v1, v2: (T, 3)) -> (t (T,), bary (T, 3))."""
    o, d = V.of(jnp.asarray(o, F32)), V.of(jnp.asarray(d, F32))
    vs = [V.of(jnp.asarray(a, F32)) for a in (v0, v1, v2)]
    t, b0, b1, b2 = triangles_t(o, d, *vs, t_min)
    return t, jnp.stack([b0, b1, b2], axis=-1)


# ---------------------------------------------------------------- scene geometry


class Geometry(NamedTuple):
    """Scene primitives as float32 arrays (any of them may be empty) and a surface index per primitive (into
    `Scene.surfaces`)."""

    sphere_center: np.ndarray  # (S, 3)
    sphere_radius: np.ndarray  # (S,)
    sphere_surface: np.ndarray  # (S,) int32
    plane_point: np.ndarray  # (P, 3)
    plane_normal: np.ndarray  # (P, 3)
    plane_surface: np.ndarray  # (P,)
    tri_v0: np.ndarray  # (T, 3)
    tri_v1: np.ndarray
    tri_v2: np.ndarray
    tri_surface: np.ndarray  # (T,)


class Hit(NamedTuple):
    """Closest hit of one ray: t (+inf on a miss), point p (re-derived on the primitive), unit geometric
    normal n (outward for spheres, as given for planes, (v1−v0)×(v2−v0) for triangles), surface index."""

    t: Any
    p: V
    n: V
    surface: Any

    @property
    def valid(self):
        return jnp.isfinite(self.t)


def _tri_arrays(geom: Geometry):
    return tuple(V.of(jnp.asarray(a, F32)) for a in (geom.tri_v0, geom.tri_v1, geom.tri_v2))


def closest_hit(geom: Geometry, o: V, d: V, t_min=0.0) -> Hit:
    """Closest intersection of one ray with every primitive of the scene (brute force over primitives).
    The hit point is re-derived on the primitive: projected onto the sphere (PBRT 3rd ed. §3.9.4), back
    onto the plane, or interpolated from barycentrics (Wächter & Binder 2019 §6.2)."""
    t = F32(INF)
    p = V.const(0.0)
    n = V.const((0.0, 0.0, 1.0))
    surface = jnp.int32(0)
    if len(geom.sphere_radius):
        center, radius = V.const(0.0), F32(1.0)
        for i in range(len(geom.sphere_radius)):
            c = V.const(geom.sphere_center[i])
            r = F32(geom.sphere_radius[i])
            ti = sphere_t(o, d, c, r, t_min)
            closer = ti < t
            t = jnp.where(closer, ti, t)
            center = vec.where(closer, c, center)
            radius = jnp.where(closer, r, radius)
            surface = jnp.where(closer, jnp.int32(geom.sphere_surface[i]), surface)
        n = vec.normalize(o + d * t - center)
        p = center + n * radius
    for i in range(len(geom.plane_surface)):
        p0 = V.const(geom.plane_point[i])
        pn = V.const(geom.plane_normal[i])
        ti = plane_t(o, d, p0, pn, t_min)
        closer = ti < t
        t = jnp.where(closer, ti, t)
        ph = o + d * ti
        ph = ph - pn * vec.dot(ph - p0, pn)
        p = vec.where(closer, ph, p)
        n = vec.where(closer, pn, n)
        surface = jnp.where(closer, jnp.int32(geom.plane_surface[i]), surface)
    if len(geom.tri_surface):
        v0, v1, v2 = _tri_arrays(geom)
        ts, b0, b1, b2 = triangles_t(o, d, v0, v1, v2, t_min)
        j = jnp.argmin(ts)
        tj = ts[j]
        closer = tj < t
        t = jnp.where(closer, tj, t)
        a0, a1, a2 = (V(a.x[j], a.y[j], a.z[j]) for a in (v0, v1, v2))
        ph = a0 * b0[j] + a1 * b1[j] + a2 * b2[j]
        nt = vec.normalize(vec.cross(a1 - a0, a2 - a0))
        p = vec.where(closer, ph, p)
        n = vec.where(closer, nt, n)
        surface = jnp.where(closer, jnp.asarray(geom.tri_surface, jnp.int32)[j], surface)
    return Hit(t, p, n, surface)


def hit_distance(geom: Geometry, o: V, d: V, t_min=0.0):
    """Distance to the closest primitive along one ray (+inf if none): the shadow-ray query."""
    t = F32(INF)
    for i in range(len(geom.sphere_radius)):
        t = jnp.minimum(t, sphere_t(o, d, V.const(geom.sphere_center[i]), F32(geom.sphere_radius[i]), t_min))
    for i in range(len(geom.plane_surface)):
        t = jnp.minimum(t, plane_t(o, d, V.const(geom.plane_point[i]), V.const(geom.plane_normal[i]), t_min))
    if len(geom.tri_surface):
        t = jnp.minimum(t, jnp.min(triangles_t(o, d, *_tri_arrays(geom), t_min)[0]))
    return t
