"""Float32 sine, cosine and arc tangent for the renderer, from multiplies, adds and one divide.

XLA's CPU backend evaluates `sin`, `cos`, `atan2` and `acos` per element through scalar library calls (measured on
the 2-core machine: 13 ns per element for atan2, 12 for acos, 5 for sin, against 0.5 for exp and 0.4 for a
divide), and duplicates them into every fusion that reads them; a render sample takes about a dozen. These are
the same functions as straight-line polynomials that XLA vectorises and can duplicate at no cost (an arc
cosine is `atan2(√(x² + z²), y)`, as `Environment._uv` takes it)
(docs/rendering.md, "Speed of the compiled pass").

Source: S. L. Moshier, *Methods and Programs for Mathematical Functions* (Prentice-Hall 1989) and its Cephes
library's single-precision `sinf`, `cosf` and `atanf`: minimax polynomials on [−π/4, π/4] for sine and cosine,
and for the arc tangent on [0, tan(π/8)] after the reduction atan(x) = π/4 + atan((x − 1)/(x + 1)) for
x in (tan(π/8), 1]. Their error is about one float32 ulp (tests/test_render_fastmath.py bounds it against
numpy in float64). Arguments are float32; the functions are elementwise and broadcast.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

F32 = jnp.float32
TAN_PI_8 = float(np.tan(np.pi / 8))  # 0.41421356


def _sin_poly(a):
    """sin a for |a| ≤ π/4 (Cephes sinf)."""
    z = a * a
    return ((F32(-1.9515295891e-4) * z + F32(8.3321608736e-3)) * z - F32(1.6666654611e-1)) * z * a + a


def _cos_poly(a):
    """cos a for |a| ≤ π/4 (Cephes cosf)."""
    z = a * a
    p = (F32(2.443315711809948e-5) * z - F32(1.388731625493765e-3)) * z + F32(4.166664568298827e-2)
    return p * z * z - F32(0.5) * z + F32(1.0)


def sincos_turns(t):
    """(sin 2πt, cos 2πt) for t in turns (any float32; the error grows with |t| as t's own rounding does, so
    keep |t| of order 1): t is reduced to the nearest quarter turn q/4 and a remainder r in [−1/8, 1/8], the
    polynomials are evaluated at 2πr and rotated by q quarter turns."""
    t = jnp.asarray(t, F32)
    q = jnp.round(F32(4.0) * t)
    a = (t - F32(0.25) * q) * F32(2.0 * np.pi)
    s, c = _sin_poly(a), _cos_poly(a)
    k = jnp.mod(q.astype(jnp.int32), 4)  # quadrant 0..3
    sin = jnp.where(k == 0, s, jnp.where(k == 1, c, jnp.where(k == 2, -s, -c)))
    cos = jnp.where(k == 0, c, jnp.where(k == 1, -s, jnp.where(k == 2, -c, s)))
    return sin, cos


def cos(x):
    """cos x (radians; |x| of order 1, as `sincos_turns`)."""
    return sincos_turns(jnp.asarray(x, F32) * F32(0.5 / np.pi))[1]


def _atan_unit(a):
    """atan a for a in [0, 1] (Cephes atanf's polynomial and its reduction at tan(π/8))."""
    big = a > F32(TAN_PI_8)
    x = jnp.where(big, (a - F32(1.0)) / (a + F32(1.0)), a)
    z = x * x
    p = (((F32(8.05374449538e-2) * z - F32(1.38776856032e-1)) * z + F32(1.99777106478e-1)) * z
         - F32(3.33329491539e-1)) * z * x + x
    return jnp.where(big, F32(np.pi / 4) + p, p)


def atan2(y, x):
    """The angle of (x, y) in (−π, π], as `numpy.arctan2` (atan2(0, 0) = 0, atan2(±0, −x) = ±π for x > 0 up
    to the sign of zero): the arc tangent of min(|x|, |y|)/max(|x|, |y|) in [0, 1], reflected into its octant."""
    y = jnp.asarray(y, F32)
    x = jnp.asarray(x, F32)
    ax, ay = jnp.abs(x), jnp.abs(y)
    hi, lo = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    r = _atan_unit(lo / jnp.where(hi > 0, hi, F32(1.0)))
    r = jnp.where(ay > ax, F32(np.pi / 2) - r, r)
    r = jnp.where(x < 0, F32(np.pi) - r, r)
    return jnp.where(y < 0, -r, r)

