"""Three-component vectors as tuples of arrays (structure of arrays) for the tracer's inner loops.

The tracer is written per ray and `jax.vmap`ped over rays; keeping x, y, z as separate scalars per ray
makes every operation elementwise on (N,) arrays after vmap, which XLA fuses into a few long loops (no
(N, 3) minor-axis reductions, transposes or copies). The formulas are those of `brdffit.geometry`
(reflect, refract with TIR, Duff et al. 2017 orthonormal basis, to_local/to_world); `tests/test_render_*`
checks that both agree. `V.array()` / `V.of(a)` convert to and from the (..., 3) arrays of the rest of the
package (model evaluation).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

F32 = jnp.float32


class V(NamedTuple):
    x: Any
    y: Any
    z: Any

    # arithmetic (a V or a scalar/array on the right)
    def __add__(a, b):
        return V(a.x + b.x, a.y + b.y, a.z + b.z) if isinstance(b, V) else V(a.x + b, a.y + b, a.z + b)

    __radd__ = __add__

    def __sub__(a, b):
        return V(a.x - b.x, a.y - b.y, a.z - b.z) if isinstance(b, V) else V(a.x - b, a.y - b, a.z - b)

    def __rsub__(a, b):
        return V(b - a.x, b - a.y, b - a.z)

    def __mul__(a, b):
        return V(a.x * b.x, a.y * b.y, a.z * b.z) if isinstance(b, V) else V(a.x * b, a.y * b, a.z * b)

    __rmul__ = __mul__

    def __truediv__(a, b):
        return V(a.x / b.x, a.y / b.y, a.z / b.z) if isinstance(b, V) else V(a.x / b, a.y / b, a.z / b)

    def __neg__(a):
        return V(-a.x, -a.y, -a.z)

    def array(self):
        """(..., 3) array."""
        return jnp.stack(jnp.broadcast_arrays(self.x, self.y, self.z), axis=-1)

    @staticmethod
    def of(a) -> V:
        a = jnp.asarray(a)
        return V(a[..., 0], a[..., 1], a[..., 2])

    @staticmethod
    def const(t) -> V:
        """float32 constants from a 3-sequence (or one number for all three)."""
        t = tuple(t) if hasattr(t, "__len__") else (t, t, t)
        return V(F32(t[0]), F32(t[1]), F32(t[2]))

    def sum(self):
        return self.x + self.y + self.z

    def max(self):
        return jnp.maximum(self.x, jnp.maximum(self.y, self.z))

    def map(self, f) -> V:
        return V(f(self.x), f(self.y), f(self.z))


ZERO = V(F32(0.0), F32(0.0), F32(0.0))


def dot(a: V, b: V):
    return a.x * b.x + a.y * b.y + a.z * b.z


def cross(a: V, b: V) -> V:
    return V(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)


def length(a: V):
    return jnp.sqrt(dot(a, a))


def normalize(a: V) -> V:
    """a/|a|; a zero vector stays zero (as `brdffit.geometry.normalize`)."""
    n = length(a)
    return a * (1.0 / jnp.where(n > 0, n, 1.0))


def where(c, a: V, b: V) -> V:
    return V(jnp.where(c, a.x, b.x), jnp.where(c, a.y, b.y), jnp.where(c, a.z, b.z))


def luminance(c: V):
    return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z


def reflect(w: V, n: V) -> V:
    """Mirror of w about n (both away from the surface): 2 (w·n) n − w (`brdffit.geometry.reflect`)."""
    return n * (2.0 * dot(w, n)) - w


def refract(w: V, n: V, eta):
    """Snell refraction of w (away from the surface, on the side of n), eta = η_w-side/η_other-side:
    returns (t, tir) exactly as `brdffit.geometry.refract` (t = reflect(w, n) where tir)."""
    cos_i = dot(w, n)
    sin2_t = eta * eta * jnp.maximum(0.0, 1.0 - cos_i * cos_i)
    tir = sin2_t >= 1.0
    cos_t = jnp.sqrt(jnp.maximum(0.0, 1.0 - sin2_t))
    t = normalize(w * (-eta) + n * (eta * cos_i - cos_t))
    return where(tir, reflect(w, n), t), tir


def onb(n: V):
    """Tangents (t, b) with (t, b, n) right-handed orthonormal — Duff et al. 2017, Listing 3, the same
    frame as `brdffit.geometry.orthonormal_basis`."""
    sign = jnp.where(n.z >= 0, F32(1.0), F32(-1.0))
    a = -1.0 / (sign + n.z)
    b = n.x * n.y * a
    t = V(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x)
    bt = V(b, sign + n.y * n.y * a, -n.y)
    return t, bt


def to_local(v: V, frame) -> V:
    """World -> shading frame (t, b, n) -> (x, y, z)."""
    t, b, n = frame
    return V(dot(v, t), dot(v, b), dot(v, n))


def to_world(v: V, frame) -> V:
    t, b, n = frame
    return t * v.x + b * v.y + n * v.z


def frame(n: V):
    t, b = onb(n)
    return t, b, n


def tangent_frame(n: V, up=(0.0, 1.0, 0.0)):
    """A shading frame (t, b, n) whose tangent t runs along the latitude lines about the world axis `up`:
    t = normalize(up × n), b = n × t — on a sphere the frame of its (u, v) parametrisation about `up` (as in
    Mitsuba's sphere: ∂p/∂u along the azimuth), so an anisotropic BRDF's x axis (its `alpha_x`, `nu`) is the
    horizontal direction of a lathe-turned or brushed sphere seen with `up` vertical. Within 1e-4 of the
    poles, where up × n vanishes, Duff's frame (`onb`) is used instead."""
    ux, uy, uz = (F32(c) for c in up)
    cx, cy, cz = uy * n.z - uz * n.y, uz * n.x - ux * n.z, ux * n.y - uy * n.x
    ln = jnp.sqrt(cx * cx + cy * cy + cz * cz)
    ok = ln > F32(1e-4)
    inv = 1.0 / jnp.where(ok, ln, F32(1.0))
    t0, b0 = onb(n)
    t = where(ok, V(cx * inv, cy * inv, cz * inv), t0)
    b = where(ok, V(n.y * t.z - n.z * t.y, n.z * t.x - n.x * t.z, n.x * t.y - n.y * t.x), b0)
    return t, b, n


def barrier(x):
    """Materialise x once (`jax.lax.optimization_barrier`). XLA's CPU fusion would otherwise re-compute a
    shared elementwise chain inside every fusion that consumes it (several times over for a long shading
    program); no computation moves across the barrier, so its consumers read the materialised values."""
    return jax.lax.optimization_barrier(x)


def where_tuple(mask, a, b):
    """Elementwise select of two equal tuples of `V`s and arrays (ray-stack entries)."""
    return tuple(where(mask, x, y) if isinstance(x, V) else jnp.where(mask, x, y) for x, y in zip(a, b, strict=True))
