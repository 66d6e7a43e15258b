"""The irradiance control variate for the environment light of a lone sphere (docs/rendering.md, "Environment
lighting of a lone sphere").

The environment's share of a BRDF surface's radiance, ∫ f(wi, wo) L(wi) cos θi dωi over the hemisphere about n,
is written as

    (c/π) E(n) + ∫ (f − c/π) L cos θi dω,      E(n) = ∫ L(ω) max(0, n·ω) dω,

with E the map's irradiance (`Environment.irradiance`, exact to its table's accuracy) and only the second term
sampled (`brdffit.render.trace.Renderer._direct`, by the same MIS techniques). This is a control variate
(Glasserman 2004, *Monte Carlo Methods in Financial Engineering*, §4.1; Kalos & Whitlock 2008, *Monte Carlo
Methods*, §4.2), unbiased for any c that does not depend on the environment samples. c is π f at the direction
60° from n at right angles to wo's plane of incidence (the lower of the two such directions for an anisotropic
surface): away from both the mirror and the retro-reflection direction, it is the diffuse level of most BRDFs,
so a Lambertian sphere gets no environment noise at all. The split is exact only where nothing occludes the
hemisphere about n: a scene of one sphere seen from outside (`applies`; a hit from inside takes c = 0).

Off by default (`Settings.env_control_variate`): it lowers each sphere's own noise, but in the sphere grid's
comparison rows each material's own c breaks the cancellation that common random numbers give the difference
images the ΔE2000 maps are made of (measured in docs/rendering.md).
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.render import vec
from brdffit.render.scene import Scene, Sphere
from brdffit.render.vec import V

F32 = jnp.float32
_SIN60, _COS60 = 0.8660254037844386, 0.5


def applies(scene: Scene, enabled: bool) -> bool:
    """Whether the renderer of `scene` uses the control variate: `enabled` (`Settings.env_control_variate`), an
    environment, and one sphere with a BRDF surface as the whole scene (convex, nothing else to cast a shadow)."""
    env = scene.environment
    return bool(
        enabled and env is not None and not env.is_black and len(scene.objects) == 1
        and isinstance(scene.objects[0], Sphere) and not scene.surfaces[0].is_delta
    )


def directions(wo_l: V, anisotropic: bool) -> list[V]:
    """The local directions at which c is read: 60° from the normal, at right angles to the plane of (n, wo) — one
    for an isotropic BRDF (the two such directions are mirror images in that plane, so f is the same at both),
    both for an anisotropic one. At normal view (wo = n) the azimuth is +y's."""
    t = vec.normalize(V(-wo_l.y, wo_l.x, jnp.zeros_like(wo_l.x)) + V(F32(1e-20), F32(0.0), F32(0.0)))
    d = V(F32(_SIN60) * t.x, F32(_SIN60) * t.y, F32(_COS60) + jnp.zeros_like(t.x))
    return [d, V(-d.x, -d.y, d.z)] if anisotropic else [d]


def coefficient(values: list[V], outside) -> V:
    """c/π (RGB): the lowest of the BRDF values at `directions` per channel, clamped to ≥ 0 (0 where not finite),
    and 0 where the hit is not `outside` (its hemisphere may be occluded)."""
    f = values[0]
    for g in values[1:]:
        f = V(*(jnp.minimum(a, b) for a, b in zip(f, g, strict=True)))
    f = V(*(jnp.where(jnp.isfinite(a), jnp.maximum(a, 0.0), 0.0) for a in f))
    return vec.where(outside, f, vec.ZERO)
