"""The ray tracer: eye rays, closest hit, direct illumination with shadow rays, Fresnel-weighted reflection
and refraction to a fixed depth, and Monte Carlo environment lighting with multiple importance sampling.

The classic recursive design (Whitted 1980; Shirley & Marschner, *Fundamentals of CG*, 4th ed., §4.5–4.8
and §13.1) written for `jax.jit`/`jax.vmap`:

- Each pixel sample traces one eye ray. The recursion to a fixed `depth` is a depth-first walk of the ray
  tree with a small explicit stack (a shift register of depth + 2 entries, so it stays elementwise under
  vmap) inside one `lax.while_loop`: the shading code is traced and compiled once, whatever the depth.
  A hit on a mirror or metal spawns a reflected child weighted by its (Fresnel) reflectance, a hit on
  glass a reflected and a refracted child weighted by F and 1 − F (exact dielectric Fresnel; TIR gives
  F = 1). Children of zero weight are not pushed, so the loop ends as soon as every pixel's tree is done
  (at most 2^(depth+1) − 1 nodes). With `split=False` one child is chosen at random in proportion to its
  weight instead (an unbiased, cheaper estimate of the same tree for Monte Carlo renders). Light that
  would need more than `depth` bounces is dropped. Radiance is not scaled by η² across an interface (it
  cancels on leaving a closed dielectric).
- Local contribution at a BRDF surface (Kajiya's rendering equation restricted to direct light):
  Σ_lights f(wi, wo) E_l cosθi V(l) for point lights (E = I/r²) and directional lights, plus the
  environment term ∫ f L_env cosθi V dω estimated with one sample from each of: cosine-weighted hemisphere,
  a GGX lobe matched to the surface (visible normals, Heitz 2018), and — where the environment has bright
  cones (sun, soft boxes) — light sampling, combined by the balance or power heuristic
  (Veach 1997, §9.2; PBRT 3rd ed. §14.3). Visibility V is a shadow ray.
- Rays leaving a surface start at `offset_ray(p, n)` (Wächter & Binder 2019) on the side they leave
  towards: no shadow acne, no self-intersection, with t_min = 0.
- Rays that miss see the environment radiance (including its cones), or the background colour.

Samples are progressive: `Renderer.render` runs passes of `spp_per_pass` samples (a Python loop over
passes; within a pass everything is one jit-compiled, pixel-vmapped program with a `fori_loop` over the
pass's samples). The image is the mean over samples, float32 linear RGB (H, W, 3).
"""

from __future__ import annotations

import collections
import dataclasses
import math
import time
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.render import sampling as smp
from brdffit.render import vec
from brdffit.render.camera import coords_of
from brdffit.render.intersect import closest_hit, hit_distance, offset_v
from brdffit.render.scene import RenderError, Scene
from brdffit.render.vec import V
from brdffit.terms import fresnel

F32 = jnp.float32


@dataclass(frozen=True)
class Settings:
    """depth: bounces of the reflection/refraction recursion; split: follow both glass children (the
    classic tree) or one chosen at random; mis: "power" or "balance"; jitter: sub-pixel jitter (None:
    when spp > 1); seed: random-number seed; spp_per_pass: samples per compiled pass; ray_offset: start
    secondary rays at the Wächter–Binder offset point (False only to demonstrate acne in tests); tile: pixels
    per tile of the compiled pass."""

    depth: int = 4
    split: bool = True
    mis: str = "power"
    jitter: bool | None = None
    seed: int = 0
    spp_per_pass: int = 4
    ray_offset: bool = True
    tile: int = 16384


class Renderer:
    """Compiled renderer for one scene, camera and image size."""

    def __init__(self, scene: Scene, camera, width: int, height: int | None = None, settings=None, **kw):
        self.scene = scene
        self.camera = camera
        self.width = int(width)
        self.height = int(height if height is not None else width)
        self.settings = settings or Settings(**kw)
        if self.settings.mis not in ("power", "balance"):
            raise RenderError(f"unknown MIS heuristic {self.settings.mis!r}; expected power or balance")
        if self.settings.depth < 0:
            raise RenderError(f"depth must be ≥ 0 (got {self.settings.depth})")
        surfaces = scene.surfaces
        self._brdf_ids = [i for i, m in enumerate(surfaces) if not m.is_delta]
        self._has_delta = any(m.is_delta for m in surfaces)
        self._has_glass = any(m.kind == "dielectric" for m in surfaces)
        env = scene.environment
        self._env = None if env is None or env.is_black else env
        self._env_light = self._env is not None and bool(self._env.cones)
        # the runtime inputs of the compiled pass: per surface (params, sampling α); delta surfaces ((), 1)
        self.dyn = tuple(
            (m.params, F32(np.clip(m.lobe_alpha, 0.02, 1.0))) if not m.is_delta else ((), F32(1.0)) for m in surfaces
        )
        self.structure = (
            tuple(m.structure() for m in surfaces), _freeze(scene.geometry), _freeze(tuple(scene.lights)),
            scene.environment, scene.background, scene.show_environment, camera, self.width, self.height,
            self.settings,
        )

    # ------------------------------------------------------------ shading of one ray

    def _miss(self, d: V, camera_ray):
        bg = V.const(self.scene.background)
        env = self.scene.environment
        if env is None:
            return bg
        L = env.radiance(d)
        if not self.scene.show_environment:
            L = vec.where(camera_ray, bg, L)
        return L

    def _spawn(self, p: V, n: V) -> V:
        return offset_v(p, n) if self.settings.ray_offset else p

    def _select(self, surface, values, default):
        """values[i] for surface i (a where-chain over the few surfaces of a scene)."""
        out = default
        for i, v in values.items():
            out = jnp.where(surface == i, v, out)
        return out

    def _direct(self, hit, wo: V, nf: V, k, dyn):
        """Direct light at a BRDF surface: lights with shadow rays + the MIS environment estimate (surface i's
        params and sampling α are dyn[i], inputs of the compiled pass)."""
        scene = self.scene
        geom = scene.geometry
        p = hit.p
        fr = vec.frame(nf)
        origin = self._spawn(p, nf)
        wo_l = vec.to_local(wo, fr)
        fr, origin, wo_l = _barrier((fr, origin, wo_l))
        # one entry per direction: world dir, local dir, scalar weight (already / pdf), RGB, shadow-ray length
        entries = []
        for light in scene.lights:
            if hasattr(light, "position"):
                lp = V.const(light.position)
                v = lp - p
                r2 = vec.dot(v, v)
                w = v * jax.lax.rsqrt(r2)
                entries.append(
                    (w, vec.to_local(w, fr), 1.0 / r2, V.const(light.intensity), vec.length(lp - origin))
                )
            else:
                dl = np.asarray(light.direction, np.float64)
                w = V.const(dl / np.linalg.norm(dl))
                entries.append((w, vec.to_local(w, fr), F32(1.0), V.const(light.irradiance), F32(np.inf)))
        env = self._env
        if env is not None:
            u = _barrier([smp.uniform(k, s) for s in range(7)])
            alpha = self._select(hit.surface, {i: dyn[i][1] for i in self._brdf_ids}, F32(1.0))
            wl = [smp.sample_cosine(u[0], u[1]), smp.sample_ggx_vndf(wo_l, alpha, u[2], u[3])]
            ww = [vec.to_world(w, fr) for w in wl]
            if self._env_light:
                w_light = env.sample_light(u[4], u[5], u[6])
                ww.append(w_light)
                wl.append(vec.to_local(w_light, fr))
            wl, ww = _barrier((wl, ww))
            pdfs = []
            for wli, wwi in zip(wl, ww, strict=True):
                row = [smp.pdf_cosine(wli), smp.pdf_ggx_vndf(wli, wo_l, alpha)]
                if self._env_light:
                    row.append(env.light_pdf(wwi))
                pdfs.append(row)
            mis = _barrier(smp.mis_weights(pdfs, self.settings.mis))
            for i, (wwi, wli) in enumerate(zip(ww, wl, strict=True)):
                pii = pdfs[i][i]
                scale = jnp.where(pii > 0, mis[i] / jnp.where(pii > 0, pii, 1.0), 0.0)
                entries.append((wwi, wli, scale, env.radiance(wwi), F32(np.inf)))
        if not entries:
            return vec.ZERO
        # scalar factors (weight · visibility · cosθi) and BRDF values, materialised once (`_barrier`)
        scalars, fs = [], []
        for w, wl_j, sw, _, tm in entries:
            t_occ = hit_distance(geom, origin, w)
            vis = (t_occ >= tm) & (wl_j.z > 0)
            scalars.append(jnp.where(vis, sw * wl_j.z, 0.0))
            f = vec.ZERO
            for i in self._brdf_ids:
                m = scene.surfaces[i]
                fi = m.eval_v(wl_j, wo_l, p if m.texture is not None else None, params=dyn[i][0])
                f = fi if len(self._brdf_ids) == 1 else vec.where(hit.surface == i, fi, f)
            fs.append(f)
        scalars, fs = _barrier((scalars, fs))
        total = vec.ZERO
        for s_j, f, (_, _, _, rgb, _) in zip(scalars, fs, entries, strict=True):
            total = total + f * rgb * s_j
        return total

    def _shade(self, o: V, d: V, k, camera_ray, dyn):
        """Local contribution of one ray, and its children [(origin, dir, weight), ...] (reflected first)."""
        scene = self.scene
        hit = _barrier(closest_hit(scene.geometry, o, d))
        valid = hit.valid
        wo = -d
        front = vec.dot(wo, hit.n) >= 0
        nf = vec.where(front, hit.n, -hit.n)
        contrib = vec.ZERO
        if self._brdf_ids:
            is_brdf = self._select(hit.surface, {i: True for i in self._brdf_ids}, False)
            contrib = vec.where(is_brdf & valid, self._direct(hit, wo, nf, k, dyn), vec.ZERO)
        contrib = vec.where(valid, contrib, self._miss(d, camera_ray))
        if not self._has_delta:
            return contrib, []
        cos_f = jnp.abs(vec.dot(wo, nf))
        w_refl, w_refr = vec.ZERO, vec.ZERO
        r_dir = vec.reflect(wo, nf)
        t_dir = r_dir
        for i, m in enumerate(scene.surfaces):
            on = valid & (hit.surface == i)
            if m.kind == "mirror":
                w_refl = vec.where(on, V.const(m.reflectance), w_refl)
            elif m.kind == "conductor":
                F = V(*(fresnel.conductor(cos_f, F32(m.eta[c]), F32(m.k[c])) for c in range(3)))
                w_refl = vec.where(on, F, w_refl)
            elif m.kind == "dielectric":
                # entering where wo is on the outward-normal side (relative index 1/η), else leaving
                eta_rel = jnp.where(front, F32(1.0 / m.ior), F32(m.ior))
                t, tir = vec.refract(wo, nf, eta_rel)
                F = fresnel.dielectric(cos_f, jnp.where(front, F32(m.ior), F32(1.0 / m.ior)))
                F = jnp.where(tir, F32(1.0), F)
                w_refl = vec.where(on, V(F, F, F), w_refl)
                w_refr = vec.where(on, V(1.0 - F, 1.0 - F, 1.0 - F), w_refr)
                t_dir = vec.where(on, t, t_dir)
        children = [(self._spawn(hit.p, nf), r_dir, w_refl)]
        if self._has_glass:
            children.append((self._spawn(hit.p, -nf), t_dir, w_refr))
        return contrib, children

    def _radiance(self, o: V, d: V, k, dyn):
        """Radiance along one camera ray for sample key k: the ray tree walked depth-first."""
        if not self._has_delta:
            return self._shade(o, d, smp.key(k, 0), jnp.bool_(True), dyn)[0]
        depth = self.settings.depth
        split = self.settings.split and self._has_glass
        cap = depth + 2 if split else 1
        empty = (V.const(0.0), V.const((0.0, 0.0, 1.0)), V.const(0.0), jnp.int32(0))
        stack = [(o, d, V.const(1.0), jnp.int32(0))] + [empty] * (cap - 1)
        stack = [
            tuple(
                jnp.asarray(x, F32) if not isinstance(x, V) else V(*(jnp.asarray(c, F32) for c in x))
                for x in e[:3]
            )
            + (jnp.asarray(e[3], jnp.int32),)
            for e in stack
        ]

        def push(stack, entry, mask):
            new = [_where_entry(mask, entry, stack[0])]
            new += [_where_entry(mask, stack[i - 1], stack[i]) for i in range(1, len(stack))]
            return new

        def body(carry):
            stack, sp, step, total = carry
            eo, ed, ew, lvl = stack[0]
            stack = stack[1:] + [stack[-1]]
            sp = sp - 1
            contrib, children = self._shade(eo, ed, smp.key(k, step), lvl == 0, dyn)
            total = total + ew * contrib
            deeper = lvl < depth
            if split:
                for co, cd, cw in reversed(children):  # reflected child ends on top
                    mask = deeper & (cw.max() > 0)
                    stack = push(stack, (co, cd, ew * cw, lvl + 1), mask)
                    sp = sp + mask.astype(jnp.int32)
            else:
                (ro, rd, rw), *rest = children
                if rest:
                    to_, td, tw = rest[0]
                    lr, lt = vec.luminance(rw), vec.luminance(tw)
                    pr = jnp.where(lr + lt > 0, lr / jnp.where(lr + lt > 0, lr + lt, 1.0), 1.0)
                    take_r = smp.uniform(smp.key(k, step), 99) < pr
                    co = vec.where(take_r, ro, to_)
                    cd = vec.where(take_r, rd, td)
                    cw = vec.where(
                        take_r, rw * (1.0 / jnp.maximum(pr, 1e-8)), tw * (1.0 / jnp.maximum(1 - pr, 1e-8))
                    )
                else:
                    co, cd, cw = ro, rd, rw
                mask = deeper & (cw.max() > 0)
                stack = push(stack, (co, cd, ew * cw, lvl + 1), mask)
                sp = sp + mask.astype(jnp.int32)
            return stack, sp, step + 1, total

        carry = (stack, jnp.int32(1), jnp.uint32(0), vec.ZERO)
        carry = jax.lax.while_loop(lambda c: c[1] > 0, body, carry)
        return carry[3]

    def _pixel_sample(self, pix, s, jitter: bool, dyn):
        k = smp.key(self.settings.seed, pix, s)
        jit = (smp.uniform(k, 101), smp.uniform(k, 102)) if jitter else None
        x, y = coords_of(pix, self.width, self.height, jit)
        o, d = self.camera.ray(x, y)
        return self._radiance(o, d, k, dyn)

    # ------------------------------------------------------------ passes

    def _pass_fn(self, n: int, jitter: bool):
        """The pass: n samples for every pixel, summed. Pixels are processed in tiles of `tile` pixels
        (a fori_loop over tiles, vmapped over the pixels of a tile) so that the shading program's
        intermediate arrays stay in cache."""
        npix = self.width * self.height
        tile = min(self.settings.tile, npix)
        n_tiles = -(-npix // tile)

        def run(start, dyn):
            sample = jax.vmap(lambda p, s: self._pixel_sample(p, s, jitter, dyn), in_axes=(0, None))

            def tile_body(t, out):
                pix = (t * tile + jnp.arange(tile, dtype=jnp.int32)).astype(jnp.uint32)

                def body(i, acc):
                    return acc + sample(pix, (start + i).astype(jnp.uint32))

                zero = jnp.zeros(tile, F32)
                acc = jax.lax.fori_loop(0, n, body, V(zero, zero, zero))
                return jax.lax.dynamic_update_slice(out, acc.array(), (t * tile, 0))

            out = jax.lax.fori_loop(0, n_tiles, tile_body, jnp.zeros((n_tiles * tile, 3), F32))
            return out[:npix]

        return run

    def compiled(self, n: int, jitter: bool):
        """The compiled pass of n samples, fn(start, dyn), and the seconds its compilation took here (0 when it
        came from the cache: passes are shared by every renderer of the same `structure`, see `_PASSES`)."""
        key = (self.structure, n, jitter)
        if key in _PASSES:
            _PASSES.move_to_end(key)
            return _PASSES[key][0], 0.0
        t0 = time.perf_counter()
        fn = jax.jit(self._pass_fn(n, jitter)).lower(jnp.uint32(0), self.dyn).compile()
        _PASSES[key] = (fn, self)  # the renderer keeps the traced closures' objects alive with the key
        while len(_PASSES) > PASS_CACHE_SIZE:
            _PASSES.popitem(last=False)
        return fn, time.perf_counter() - t0

    def pass_size(self, spp: int) -> int:
        n = max(1, min(self.settings.spp_per_pass, spp))
        while spp % n:
            n -= 1
        return n

    def jitter(self, spp: int) -> bool:
        return self.settings.jitter if self.settings.jitter is not None else spp > 1

    def compile(self, spp: int) -> float:
        """Compile the pass used for `spp` samples; returns the compile time in seconds."""
        return self.compiled(self.pass_size(spp), self.jitter(spp))[1]

    def render(self, spp: int = 1, callback=None) -> np.ndarray:
        """Linear RGB image (H, W, 3) float32, the mean of `spp` samples per pixel, rendered progressively
        (callback(samples_done, image_so_far) after each pass, if given)."""
        spp = int(spp)
        if spp < 1:
            raise RenderError(f"samples per pixel must be ≥ 1 (got {spp})")
        n = self.pass_size(spp)
        fn, _ = self.compiled(n, self.jitter(spp))
        acc = None
        for j in range(math.ceil(spp / n)):
            out = fn(jnp.uint32(j * n), self.dyn)
            acc = out if acc is None else acc + out
            if callback is not None:
                callback((j + 1) * n, self._image(acc / ((j + 1) * n)))
        return self._image(acc / spp)

    def _image(self, flat):
        return np.asarray(flat, np.float32).reshape(self.height, self.width, 3)

    def trace_rays(self, o, d, sample: int = 0) -> np.ndarray:
        """Radiance (N, 3) along given world rays (o, d: (N, 3)) — the same recursion as for eye rays."""
        o = jnp.asarray(o, F32).reshape(-1, 3)
        d = jnp.asarray(d, F32).reshape(-1, 3)
        d = d / jnp.linalg.norm(d, axis=-1, keepdims=True)
        idx = jnp.arange(o.shape[0], dtype=jnp.uint32)

        dyn = self.dyn

        def one(a, b, i):
            return self._radiance(V.of(a), V.of(b), smp.key(self.settings.seed, i, sample), dyn).array()

        return np.asarray(jax.jit(jax.vmap(one))(o, d, idx))


#: Compiled passes by (renderer structure, samples per pass, jitter), least recently used last out: a scene whose
#: surfaces differ only in params and sampling α (every fit of one model, every NBRDF network on the sphere)
#: reuses the compiled program (XLA compilation is ~2 s of a 0.05 s sphere render).
_PASSES: collections.OrderedDict = collections.OrderedDict()
PASS_CACHE_SIZE = 64


def _freeze(x):
    """A hashable stand-in for scene data (arrays by value, dataclasses by type and fields)."""
    if isinstance(x, np.ndarray | jax.Array):
        a = np.asarray(x)
        return ("array", a.shape, a.dtype.str, a.tobytes())
    if isinstance(x, tuple | list):
        return tuple(_freeze(v) for v in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x), tuple(_freeze(getattr(x, f.name)) for f in dataclasses.fields(x)))
    return x


def _barrier(x):
    """Materialise x once (`jax.lax.optimization_barrier`). XLA's CPU fusion would otherwise re-compute a
    shared elementwise chain inside every fusion that consumes it (several times over for a long shading
    program); no computation moves across the barrier, so its consumers read the materialised values."""
    return jax.lax.optimization_barrier(x)


def _where_entry(mask, a, b):
    return tuple(
        vec.where(mask, x, y) if isinstance(x, V) else jnp.where(mask, x, y)
        for x, y in zip(a, b, strict=True)
    )


def render(
    scene: Scene, camera, width: int, height: int | None = None, spp: int = 1, **settings
) -> np.ndarray:
    """Render a scene: linear RGB float32 (H, W, 3). Keyword settings as in `Settings`."""
    return Renderer(scene, camera, width, height, Settings(**settings)).render(spp)
