"""Scenes: surfaces, lights, objects, and the preset scenes of `brdffit render`.

Surfaces (`Surface`, how the tracer shades an object):
- a BRDF surface: any callable f(wi, wo) -> (..., 3) in the local shading frame (normal +z, docs/conventions.md),
  optionally multiplied by a texture of the world position — a registry model with params
  (`from_model`), a fitted result (`from_result`, a results.jsonl line), or measured data evaluated
  directly (`from_measured`, a `brdffit.data.material.Material`; NaN, invalid data, shades as 0);
- a delta (specular) surface, traced Whitted-style (Whitted 1980; Shirley & Marschner §4.8, §13.1):
  `mirror` (constant reflectance), `conductor` (exact n + ik Fresnel), `glass` (dielectric: Fresnel-weighted
  reflection and refraction, total internal reflection).

BRDF importance sampling of an arbitrary model (documented choice): a GGX lobe around the mirror direction
(visible-normal sampling, Heitz 2018) whose roughness α is *matched* to the surface —
the model's own `sampling_roughness(params)` where it declares one (its α or m; α = √(2/(n+2)) for a
Phong-type exponent n, Walter et al. 2007 §5.2), else estimated from the BRDF itself (`estimate_lobe_alpha`:
the half-width at half maximum of its specular peak on the θd = 0 slice, inverted through the GGX NDF). That
proposal is always combined with cosine sampling (and light sampling of the environment's bright cones) by multiple
importance sampling (Veach 1997), so the estimate stays unbiased whatever the match.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.errors import BrdffitError
from brdffit.render.environment import Environment
from brdffit.render.intersect import Geometry
from brdffit.render.scalarize import params_spec, scalarizable, scalarize
from brdffit.render.vec import V

F32 = jnp.float32

KINDS = ("brdf", "mirror", "conductor", "dielectric", "rough-dielectric")


class RenderError(BrdffitError):
    """A scene or render request that cannot be carried out (one clear line)."""


def _rgb(x) -> tuple:
    return tuple(float(c) for c in np.broadcast_to(np.asarray(x, np.float64), (3,)))


def _safe(shader: Callable, x64: bool = False) -> Callable:
    """shader(params, wi, wo) evaluated in float32 — traced with x64 off (unless `x64`), so float64 constants
    inside a model do not promote the renderer's arithmetic — broadcast to (..., 3), and NaN/inf (invalid data)
    shaded as 0. Returns g(params, wi, wo)."""

    def g(params, wi, wo):
        with jax.enable_x64(x64), warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Explicitly requested dtype float64")
            out = jnp.asarray(shader(params, jnp.asarray(wi, F32), jnp.asarray(wo, F32)))
            out = jnp.broadcast_to(out, jnp.shape(wi)[:-1] + (3,)).astype(F32)
            return jnp.where(jnp.isfinite(out), out, 0.0)

    return g


@functools.lru_cache(maxsize=256)
def _safe_shader(shader: Callable, x64: bool = False) -> tuple[Callable, Callable]:
    """(safe shader, jax.jit of it) for `shader`, one pair per (shader, x64): the same function object for every
    surface of a model, so that traces, replays and compiled render passes are shared between its params."""
    g = _safe(shader, x64)
    return g, jax.jit(g)


def _f32_faithful(shader: Callable, params) -> bool:
    """Whether shader(params, ...) evaluated in float32 (x64 off) agrees with float64 on a spread of directions
    (1e-3 relative to the largest value); models that need float64 internally are then traced with x64 on."""
    th = np.radians(np.array([0.0, 20.0, 40.0, 60.0, 75.0]))
    ti, to = np.meshgrid(th, th, indexing="ij")
    wi = np.stack([np.sin(ti), 0 * ti, np.cos(ti)], -1).reshape(-1, 3).astype(np.float32)
    wo = np.stack([-np.sin(to) * 0.8, np.sin(to) * 0.6, np.cos(to)], -1).reshape(-1, 3).astype(np.float32)
    a = np.asarray(_safe_shader(shader)[1](params, wi, wo), np.float64)
    b = np.asarray(_safe_shader(shader, x64=True)[1](params, wi, wo), np.float64)
    scale = max(np.abs(b).max(), 1e-12)
    return bool(np.all(np.abs(a - b) <= 1e-3 * scale))


@functools.lru_cache(maxsize=512)
def _scalarizable(shader: Callable, tree, leaf_specs, n_args: int) -> bool:
    params = jax.tree_util.tree_unflatten(tree, [jnp.zeros(x.shape, x.dtype) + 0.5 for x in leaf_specs])
    return scalarizable(shader, n_args, params=params)


def _no_params(fn: Callable) -> Callable:
    """A shader (params, wi, wo) -> fn(wi, wo) for a plain BRDF callable (params ())."""
    return lambda params, wi, wo: fn(wi, wo)


@dataclass(frozen=True, eq=False)
class Surface:
    """How the tracer shades an object: `kind` is "brdf" or a delta surface ("mirror", "conductor",
    "dielectric").

    A BRDF surface is `shader(params, wi, wo) -> (..., 3)` (float32, local frame) at `params` (a pytree of
    arrays, () for none), times `texture(p)` if given. The params are inputs of the compiled render pass, not
    constants in it: surfaces that share a shader and differ only in params (every fit of one model, every
    NBRDF network) share one compiled pass (`brdffit.render.trace`). `lobe_alpha` (the GGX α of BRDF
    importance sampling) is an input too."""

    name: str = ""
    kind: str = "brdf"
    shader: Callable | None = None
    params: Any = ()
    texture: Callable | None = None
    lobe_alpha: float = 1.0
    reflectance: tuple = (1.0, 1.0, 1.0)  # mirror
    eta: tuple = (1.5, 1.5, 1.5)  # conductor n
    k: tuple = (0.0, 0.0, 0.0)  # conductor k
    ior: float = 1.5  # dielectric, rough-dielectric
    roughness: float = 0.0  # rough-dielectric: GGX α
    # an anisotropic BRDF (its value depends on the azimuth about the normal): shaded in the tangent frame of
    # `brdffit.render.vec.tangent_frame` (x along the latitude lines about the world's up axis), not Duff's
    anisotropic: bool = False
    lobe_alpha_y: float | None = None  # anisotropic: the sampling GGX α along y (`lobe_alpha` is then along x)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise RenderError(f"unknown surface kind {self.kind!r}; expected one of {', '.join(KINDS)}")
        if self.kind == "brdf" and self.shader is None:
            raise RenderError(f"surface {self.name!r}: a brdf surface needs a shader")
        params = jax.tree_util.tree_map(lambda x: np.asarray(x, np.float32), self.params)
        object.__setattr__(self, "params", params)
        # replay on separate x, y, z scalars where possible (see brdffit.render.scalarize)
        ok = self.shader is not None and _scalarizable(self.shader, *params_spec(params), 2)
        object.__setattr__(self, "_scalar_brdf", ok)
        object.__setattr__(self, "_scalar_tex", self.texture is not None and scalarizable(self.texture, 1))

    @property
    def lobe_alphas(self) -> tuple[float, float]:
        """(αx, αy) of the anisotropic GGX VNDF that importance-samples the surface (both `lobe_alpha` when
        isotropic)."""
        return (self.lobe_alpha, self.lobe_alpha if self.lobe_alpha_y is None else self.lobe_alpha_y)

    def sampling_input(self, pair: bool):
        """The tracer's input for the GGX proposal: α (float32), or (αx, αy) with `pair` (the anisotropic VNDF
        of a tangent-frame scene), clipped to [0.02, 1]; 1 for a delta surface (unused)."""
        if self.is_delta:
            return np.ones(2, np.float32) if pair else F32(1.0)
        a = self.lobe_alphas if pair else self.lobe_alpha
        return np.clip(np.asarray(a, np.float32), 0.02, 1.0)

    def brdf(self, wi, wo):
        """f (..., 3) at the surface's params for local directions (arrays)."""
        return self.shader(self.params, wi, wo)

    def eval_v(self, wi: V, wo: V, p: V | None = None, params=None) -> V:
        """As `eval`, on `V` vectors of scalars (the tracer's per-ray form), at `params` (default the surface's;
        the tracer passes its traced inputs)."""
        params = self.params if params is None else params
        if self._scalar_brdf:
            f = scalarize(self.shader, wi, wo, params=params)
        else:
            f = V.of(self.shader(params, wi.array(), wo.array()))
        if self.texture is not None and p is not None:
            f = f * (scalarize(self.texture, p) if self._scalar_tex else V.of(self.texture(p.array())))
        return f

    @property
    def is_delta(self) -> bool:
        return self.kind != "brdf"

    def structure(self) -> tuple:
        """Everything of the surface a compiled render pass depends on except its params' values and
        lobe_alpha (hashable; the key of the pass cache)."""
        return (self.kind, self.shader, self.texture, *params_spec(self.params), self.reflectance, self.eta, self.k,
                self.ior, self.roughness, self.anisotropic, self._scalar_brdf, self._scalar_tex)

    def eval(self, wi, wo, p=None):
        """f (..., 3) for local directions (times the texture at world points p, if any)."""
        f = self.brdf(wi, wo)
        if self.texture is not None and p is not None:
            f = f * self.texture(p)
        return f


# ---------------------------------------------------------------- surface factories


def from_shader(shader: Callable, params, name: str = "", lobe_alpha: float | None = None, texture=None,
                anisotropic: bool = False, lobe_alpha_y: float | None = None) -> Surface:
    """A BRDF surface from a jax-traceable shader(params, wi, wo) -> (..., 3) (local frame) at `params` (a
    pytree of arrays). Every surface made from one shader object shares its traces and compiled render passes;
    a shader that loses accuracy in float32 is traced with x64 on (checked at these params)."""
    params = jax.tree_util.tree_map(lambda x: np.asarray(x, np.float32), params)
    safe, safe_jit = _safe_shader(shader)
    if not _f32_faithful(shader, params):
        safe, safe_jit = _safe_shader(shader, x64=True)
    if lobe_alpha is None:
        lobe_alpha = estimate_lobe_alpha(functools.partial(safe_jit, params))
        if anisotropic and lobe_alpha_y is None:  # the y axis's peak width: the slice in the y–z plane
            lobe_alpha_y = estimate_lobe_alpha(functools.partial(safe_jit, params), axis=1)
    return Surface(name=name, kind="brdf", shader=safe, params=params, texture=texture, lobe_alpha=float(lobe_alpha),
                   anisotropic=anisotropic, lobe_alpha_y=None if lobe_alpha_y is None else float(lobe_alpha_y))


def from_function(fn: Callable, name: str = "", lobe_alpha: float | None = None, texture=None) -> Surface:
    """A BRDF surface from any f(wi, wo) -> (..., 3) (local frame). jax-traceable functions run inside
    the compiled renderer; others (e.g. NumPy code) are called back on the host via `jax.pure_callback`.
    Its values are constants of the render pass (use `from_shader` to share compiled passes between params)."""
    wi = jax.ShapeDtypeStruct((4, 3), F32)
    try:
        jax.eval_shape(fn, wi, wi)
        traced = fn
    except Exception:  # not traceable: host callback, vectorised over the batch

        def host(a, b):
            return np.asarray(fn(np.asarray(a), np.asarray(b)), np.float32).reshape(a.shape[:-1] + (3,))

        def traced(a, b):
            out = jax.ShapeDtypeStruct(a.shape[:-1] + (3,), F32)
            return jax.pure_callback(host, out, a, b, vmap_method="broadcast_all")

    return from_shader(_no_params(traced), (), name=name, lobe_alpha=lobe_alpha, texture=texture)


def lambert(albedo=0.8, name: str = "lambert") -> Surface:
    """Ideal diffuse f = ρ/π (upper hemisphere only)."""
    rho = jnp.asarray(_rgb(albedo), F32)

    def f(wi, wo):
        up = (wi[..., 2] > 0) & (wo[..., 2] > 0)
        return jnp.where(up[..., None], rho / jnp.pi, 0.0)

    return Surface(name=name, kind="brdf", shader=_no_params(f), lobe_alpha=1.0)


def checker(albedo_a=(0.85, 0.85, 0.85), albedo_b=(0.12, 0.12, 0.12), scale=1.0, name="checker") -> Surface:
    """Lambertian ground with a checkerboard albedo in world x, z (squares of side `scale`)."""
    a = jnp.asarray(_rgb(albedo_a), F32)
    b = jnp.asarray(_rgb(albedo_b), F32)

    def tex(p):
        i = jnp.floor(p[..., 0] / scale) + jnp.floor(p[..., 2] / scale)
        odd = jnp.mod(i, 2.0) > 0.5
        return jnp.where(odd[..., None], b, a)

    base = lambert(1.0)
    return Surface(name=name, kind="brdf", shader=base.shader, texture=tex, lobe_alpha=1.0)


def mirror(reflectance=1.0, name="mirror") -> Surface:
    return Surface(name=name, kind="mirror", reflectance=_rgb(reflectance))


def conductor(eta=(0.2, 0.45, 1.5), k=(3.6, 2.4, 1.9), name="metal") -> Surface:
    """Smooth metal with exact conductor Fresnel (default: roughly gold in linear sRGB)."""
    return Surface(name=name, kind="conductor", eta=_rgb(eta), k=_rgb(k))


def glass(ior=1.5, name="glass") -> Surface:
    """Smooth glass: exact dielectric Fresnel, reflected and refracted children (delta)."""
    return Surface(name=name, kind="dielectric", ior=float(ior))


def rough_glass(ior=1.5, alpha=0.15, name="rough glass") -> Surface:
    """Rough glass: the GGX microfacet BSDF of Walter et al. 2007 (`brdffit.render.dielectric`), reflection and
    transmission, path-traced with next-event estimation (`brdffit.render.trace`)."""
    if not 0 < alpha <= 1.0 or not ior > 1.0:
        raise RenderError(f"rough glass needs 0 < alpha ≤ 1 and ior > 1 (got alpha {alpha}, ior {ior})")
    return Surface(name=name, kind="rough-dielectric", ior=float(ior), roughness=float(alpha))


@functools.cache
def _model_shader(model) -> Callable:
    """shader(params, wi, wo) = model.eval(params, wi, wo): one function object per model, so that every fit of
    it shares the render's traces and compiled passes."""

    def shader(params, wi, wo):
        return model.eval(params, wi, wo)

    return shader


def from_model(model, params: dict | None = None, name: str | None = None) -> Surface:
    """A registry model (name or `Model`) with params (a dict of numbers/lists; missing → defaults)."""
    from brdffit.models import get_model  # importing brdffit.models registers every model family

    if isinstance(model, str):
        model = get_model(model)  # 'microfacet:NDF:G:F' names included
    p = model.params_from(params or {})
    alpha = model.sampling_roughness(p) if model.sampling_roughness is not None else None
    alpha_y = None
    if model.anisotropic and model.roughness_axes is not None:
        alpha, alpha_y = model.roughness_axes(p)
    return from_shader(_model_shader(model), p, name=name or model.name, lobe_alpha=alpha,
                       anisotropic=model.anisotropic, lobe_alpha_y=alpha_y)


def from_result(line: dict, name: str | None = None) -> Surface:
    """A BRDF surface from one results.jsonl record (keys material, model, params, ...)."""
    try:
        model, params = line["model"], line["params"]
    except (KeyError, TypeError):
        raise RenderError(
            f"not a results.jsonl record (needs 'model' and 'params'): {line!r}"[:200]
        ) from None
    return from_model(model, params, name=name or f"{model}")


def from_measured(material, name: str | None = None) -> Surface:
    """A BRDF surface of measured data (a `brdffit.data.material.Material`) evaluated directly; NaN (invalid)
    shades as 0. A material that declares its `shader` (an NBRDF network, a synthetic recipe) renders through
    it, so materials of one kind share a compiled render pass."""
    angle = float(getattr(material, "tangent_angle", 0.0))
    if getattr(material, "shader", None) is not None:
        fn, params = material.shader
        if angle != 0.0:  # shaded in the material's tangent frame (`Material.in_tangent_frame`)
            from brdffit.data.material import rotated_shader

            fn, params = rotated_shader(fn), (params, np.float32(angle))
        return from_shader(fn, params, name=name or material.name,
                           anisotropic=getattr(material, "anisotropic", False))
    if angle != 0.0:
        return from_function(material.in_tangent_frame, name=name or material.name)
    return from_function(material.evaluate, name=name or material.name)


def estimate_lobe_alpha(brdf: Callable, axis: int = 0) -> float:
    """GGX roughness matched to a BRDF's specular peak (used for BRDF importance sampling).

    On the θd = 0 slice (wi = wo = h at angle θh from the normal, h in the x–z plane; `axis` 1: the y–z plane,
    the second roughness of an anisotropic BRDF) the BRDF is sampled at θh ∈ [0, 80°);
    with the floor taken as its minimum over θh ∈ [45°, 80°) (the diffuse part), the angle θ½ where the
    peak above the floor falls to half is found, and α = tan θ½ / √(√2 − 1) — the GGX NDF's half width at
    half maximum, D(θ½) = D(0)/2, for small α. A flat slice (no peak) gives α = 1."""
    th = np.radians(np.linspace(0.0, 80.0, 161, endpoint=False))
    s, z = np.sin(th), np.zeros_like(th)
    w = np.stack([s, z, np.cos(th)] if axis == 0 else [z, s, np.cos(th)], -1).astype(np.float32)
    g = np.asarray(brdf(jnp.asarray(w), jnp.asarray(w)), np.float64).mean(axis=-1)
    g = np.where(np.isfinite(g), g, 0.0)
    floor = g[th >= np.radians(45.0)].min()
    peak = g[0] - floor
    if not peak > 0.5 * max(floor, 1e-12):
        return 1.0
    below = np.nonzero(g - floor <= 0.5 * peak)[0]
    if len(below) == 0:
        return 1.0
    j = below[0]
    # linear interpolation between samples j-1 and j
    g0, g1 = g[j - 1] - floor, g[j] - floor
    s = (g0 - 0.5 * peak) / max(g0 - g1, 1e-30)
    t_half = th[j - 1] + s * (th[j] - th[j - 1])
    return float(np.clip(np.tan(t_half) / np.sqrt(np.sqrt(2.0) - 1.0), 0.02, 1.0))


# ---------------------------------------------------------------- lights and objects


@dataclass(frozen=True)
class PointLight:
    """Isotropic point light: `intensity` (RGB, W/sr); irradiance I cosθ / r²."""

    position: tuple
    intensity: tuple = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class DirectionalLight:
    """Light from infinitely far in `direction` (towards the light) with irradiance `irradiance` (RGB) on a
    surface facing it."""

    direction: tuple
    irradiance: tuple = (1.0, 1.0, 1.0)


@dataclass(frozen=True, eq=False)
class Sphere:
    center: tuple
    radius: float
    surface: Surface


@dataclass(frozen=True, eq=False)
class Plane:
    point: tuple
    normal: tuple
    surface: Surface


@dataclass(frozen=True, eq=False)
class Mesh:
    """Triangles: vertices (V, 3) and faces (F, 3) of vertex indices."""

    vertices: np.ndarray
    faces: np.ndarray
    surface: Surface


def quad(corner, edge1, edge2, surface: Surface) -> Mesh:
    """A parallelogram as two triangles sharing the diagonal corner → corner + edge1 + edge2."""
    c = np.asarray(corner, np.float64)
    e1 = np.asarray(edge1, np.float64)
    e2 = np.asarray(edge2, np.float64)
    v = np.stack([c, c + e1, c + e1 + e2, c + e2])
    return Mesh(v, np.array([[0, 1, 2], [0, 2, 3]]), surface)


@dataclass(frozen=True, eq=False)
class Scene:
    """Objects, lights and an optional environment. Rays that miss everything see the environment
    (or `background` where there is none, or for camera rays when `show_environment` is False)."""

    objects: Sequence = ()
    lights: Sequence = ()
    environment: Environment | None = None
    background: tuple = (0.0, 0.0, 0.0)
    show_environment: bool = True
    surfaces: tuple = field(init=False, default=())  # distinct surfaces; primitives index into it
    geometry: Geometry = field(init=False, default=None)

    def __post_init__(self):
        surfaces: list[Surface] = []

        def sid(m: Surface) -> int:
            for i, x in enumerate(surfaces):
                if x is m:
                    return i
            surfaces.append(m)
            return len(surfaces) - 1

        sc, sr, sm, pp, pn, pm, t0, t1, t2, tm = ([] for _ in range(10))
        for ob in self.objects:
            if isinstance(ob, Sphere):
                sc.append(ob.center)
                sr.append(ob.radius)
                sm.append(sid(ob.surface))
            elif isinstance(ob, Plane):
                n = np.asarray(ob.normal, np.float64)
                pp.append(ob.point)
                pn.append(n / np.linalg.norm(n))
                pm.append(sid(ob.surface))
            elif isinstance(ob, Mesh):
                v = np.asarray(ob.vertices, np.float64)
                f = np.asarray(ob.faces, np.int64)
                i = sid(ob.surface)
                for a, b, c in f:
                    t0.append(v[a])
                    t1.append(v[b])
                    t2.append(v[c])
                    tm.append(i)
            else:
                raise RenderError(f"unknown scene object {type(ob).__name__}")
        if not surfaces:
            raise RenderError("the scene has no objects")

        def arr(x, shape):
            return np.asarray(x, np.float32).reshape(shape)

        geom = Geometry(
            arr(sc, (-1, 3)),
            arr(sr, (-1,)),
            np.asarray(sm, np.int32),
            arr(pp, (-1, 3)),
            arr(pn, (-1, 3)),
            np.asarray(pm, np.int32),
            arr(t0, (-1, 3)),
            arr(t1, (-1, 3)),
            arr(t2, (-1, 3)),
            np.asarray(tm, np.int32),
        )
        object.__setattr__(self, "surfaces", tuple(surfaces))
        object.__setattr__(self, "geometry", geom)
        object.__setattr__(self, "background", _rgb(self.background))


def freeze(x):
    """A hashable stand-in for scene data (arrays by value, dataclasses by type and fields): the keys of the
    compiled-pass cache (`brdffit.render.trace`)."""
    if isinstance(x, np.ndarray | jax.Array):
        a = np.asarray(x)
        return ("array", a.shape, a.dtype.str, a.tobytes())
    if isinstance(x, tuple | list):
        return tuple(freeze(v) for v in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x), tuple(freeze(getattr(x, f.name)) for f in dataclasses.fields(x)))
    return x
