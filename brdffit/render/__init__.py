"""A small JAX ray tracer for looking at BRDFs (Shirley & Marschner, *Fundamentals of CG*, ch. 4 and 13;
Whitted 1980; PBRT 3rd ed.).

- `camera`: PerspectiveCamera, OrthographicCamera (e, u, v, w; rays P(t) = e + t r).
- `intersect`: sphere (Haines et al. 2019), plane, watertight triangle (Woop, Benthin & Wald 2013), closest
  hit, the Wächter & Binder 2019 spawn offset.
- `scene`: surfaces (`Surface`: registry model, fitted result, measured data, mirror, conductor, glass, checker),
  point/directional lights, spheres, planes, meshes, presets (`sphere_scene`, `glass_metal_scene`).
- `environment`: procedural HDR environments (constant, sky + sun, studio) with light sampling.
- `trace`: `Renderer` / `render` — direct light with shadow rays, Fresnel-weighted reflection/refraction to a
  fixed depth, MIS environment lighting (Veach 1997), progressive samples; jit-compiled, vmapped over pixels.
- `image`: tone mapping, sRGB PNG, HDR .npy, ΔE2000; `compare`: the sphere grid; `command`: `brdffit render`.
"""

from brdffit.render.camera import OrthographicCamera, PerspectiveCamera  # noqa: F401
from brdffit.render.scene import (  # noqa: F401
    DirectionalLight,
    Mesh,
    Plane,
    PointLight,
    RenderError,
    Scene,
    Sphere,
    Surface,
    checker,
    conductor,
    from_function,
    from_measured,
    from_model,
    from_result,
    glass,
    lambert,
    mirror,
    quad,
)
from brdffit.render.trace import Renderer, Settings, render  # noqa: F401
