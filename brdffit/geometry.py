"""Shading-frame geometry: spherical coordinates, Rusinkiewicz half/difference coordinates, reflect, refract.

All functions are batched over leading axes: vectors have shape (..., 3), angles shape (...).
Directions point away from the surface (docs/conventions.md); the local frame has its normal along +z.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

Z = np.array([0.0, 0.0, 1.0])  # numpy: takes the float width of the trace it enters


def dot(a, b):
    """Inner product over the last axis: (..., 3) x (..., 3) -> (...)."""
    return jnp.sum(a * b, axis=-1)


def norm(v):
    return jnp.sqrt(dot(v, v))


def normalize(v):
    """v / |v| over the last axis (a zero vector stays zero instead of becoming NaN)."""
    n = norm(v)[..., None]
    return v / jnp.where(n > 0, n, 1.0)


def cross(a, b):
    return jnp.cross(a, b)


def spherical_to_cartesian(theta, phi):
    """(θ, φ) -> unit vector (sinθ cosφ, sinθ sinφ, cosθ)."""
    st = jnp.sin(theta)
    return jnp.stack([st * jnp.cos(phi), st * jnp.sin(phi), jnp.cos(theta)], axis=-1)


def cartesian_to_spherical(v):
    """Unit vector -> (θ, φ) with θ ∈ [0, π], φ ∈ (−π, π]."""
    theta = jnp.arccos(jnp.clip(v[..., 2], -1.0, 1.0))
    phi = jnp.arctan2(v[..., 1], v[..., 0])
    return theta, phi


def rotate_z(v, angle):
    """Rotate vectors about +z by `angle` (right-handed)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


def rotate_y(v, angle):
    """Rotate vectors about +y by `angle` (right-handed)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], axis=-1)


def half_vector(wi, wo):
    """h = (wi + wo)/|wi + wo|."""
    return normalize(wi + wo)


def io_to_half_diff(wi, wo):
    """(wi, wo) -> (θh, φh, θd, φd), Rusinkiewicz 1998 §3.

    h = normalize(wi + wo); d = wi expressed in the frame where h is the pole: d = R_y(−θh) R_z(−φh) wi.
    """
    h = half_vector(wi, wo)
    theta_h, phi_h = cartesian_to_spherical(h)
    d = rotate_y(rotate_z(wi, -phi_h), -theta_h)
    theta_d, phi_d = cartesian_to_spherical(d)
    return theta_h, phi_h, theta_d, phi_d


def half_diff_to_io(theta_h, phi_h, theta_d, phi_d):
    """(θh, φh, θd, φd) -> (wi, wo), the inverse of `io_to_half_diff` (Rusinkiewicz 1998 §3).

    wi = R_z(φh) R_y(θh) d(θd, φd); wo = 2 (wi·h) h − wi.
    """
    h = spherical_to_cartesian(theta_h, phi_h)
    d = spherical_to_cartesian(theta_d, phi_d)
    wi = rotate_z(rotate_y(d, theta_h), phi_h)
    wo = reflect(wi, h)
    return wi, wo


def reflect(w, n):
    """Mirror of w about the axis n (both pointing away from the surface): 2 (w·n) n − w."""
    return 2.0 * dot(w, n)[..., None] * n - w


def refract(w, n, eta):
    """Refract w (pointing away from the surface, on the side of n) through the interface.

    eta = η_incident / η_transmitted (ratio of refractive indices, the side of w over the other side).
    Snell–Descartes: η_i sinθ_i = η_t sinθ_t. Returns (t, tir) where t is the transmitted direction
    (pointing away from the surface, on the other side, unit length) and tir is True where total internal
    reflection occurs (there t is the mirror direction `reflect(w, n)`).
    """
    eta = jnp.asarray(eta)
    cos_i = dot(w, n)
    sin2_t = eta**2 * jnp.maximum(0.0, 1.0 - cos_i**2)
    tir = sin2_t >= 1.0
    cos_t = jnp.sqrt(jnp.maximum(0.0, 1.0 - sin2_t))
    t = -eta[..., None] * w + (eta * cos_i - cos_t)[..., None] * n
    t = jnp.where(tir[..., None], reflect(w, n), normalize(t))
    return t, tir


def orthonormal_basis(n):
    """Two unit tangents (t, b) with (t, b, n) right-handed orthonormal (Duff et al. 2017, 'Building an
    Orthonormal Basis, Revisited', Listing 3), branch-free and batched."""
    sign = jnp.where(n[..., 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[..., 2])
    b = n[..., 0] * n[..., 1] * a
    t = jnp.stack([1.0 + sign * n[..., 0] ** 2 * a, sign * b, -sign * n[..., 0]], axis=-1)
    bt = jnp.stack([b, sign + n[..., 1] ** 2 * a, -n[..., 1]], axis=-1)
    return t, bt


def to_local(v, n):
    """World vector -> shading frame with normal n mapped to +z."""
    t, b = orthonormal_basis(n)
    return jnp.stack([dot(v, t), dot(v, b), dot(v, n)], axis=-1)


def to_world(v, n):
    """Shading-frame vector (normal = +z) -> world, inverse of `to_local`."""
    t, b = orthonormal_basis(n)
    return v[..., 0:1] * t + v[..., 1:2] * b + v[..., 2:3] * n


def above(wi, wo):
    """True where both directions are strictly above the horizon (z > 0)."""
    return (wi[..., 2] > 0) & (wo[..., 2] > 0)


def cos_theta(w):
    return w[..., 2]


def tan2_theta(w):
    """tan²θ of a direction (z axis), +inf at the horizon."""
    c2 = w[..., 2] ** 2
    return jnp.maximum(0.0, 1.0 - c2) / c2
