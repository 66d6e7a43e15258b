"""The ray tracer (docs/rendering.md, "Shading"): eye rays, closest hit, direct light with shadow rays,
Fresnel-weighted reflection and refraction of delta surfaces to a fixed depth, rough glass path-traced with
next-event estimation, and Monte Carlo environment lighting with multiple importance sampling.

The classic recursive design (Whitted 1980; Shirley & Marschner, *Fundamentals of CG*, 4th ed., §4.5–4.8
and §13.1) written for `jax.jit`/`jax.vmap`:

- Each pixel sample traces one eye ray. The recursion to a fixed `depth` is a depth-first walk of the ray
  tree with a small explicit stack (a shift register of depth + 2 entries, so it stays elementwise under
  vmap) inside one `lax.while_loop`: the shading code is traced and compiled once, whatever the depth.
  Mirrors and metals spawn a reflected child, smooth glass a reflected and a refracted one (F and 1 − F;
  TIR F = 1), rough glass one BSDF-sampled child (`_rough_glass`). With `split=False` one child is chosen at
  random in proportion to its weight. Radiance is not scaled by η² across an interface.
- BRDF surfaces: Σ_lights f E cosθi V plus the environment integral from one sample of each technique
  (cosine, GGX visible normals, the map's light sampling), MIS-combined (Veach 1997, §9.2); V is a shadow ray,
  attenuated by 1 − F through glass (`_transmittance`).
- Rays leaving a surface start at `offset_ray(p, n)` (Wächter & Binder 2019); misses see the environment.
- Sample numbers: padded Owen-scrambled Sobol' (`brdffit.render.sobol`) per (seed, pixel, replica).

`Renderer.render(spp)` runs passes of `spp_per_pass` samples (one jit-compiled, pixel-vmapped program per
pass, shared by every renderer of the same structure, `_PASSES`); `brdffit.render.progressive` renders until
converged. The image is the mean over samples, float32 linear RGB (H, W, 3).
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.render import control_variate, dielectric, sobol, tiles, vec
from brdffit.render import sampling as smp
from brdffit.render.camera import coords_of
from brdffit.render.environment import as_jax_tables
from brdffit.render.intersect import closest_hit, hit_distance, offset_v
from brdffit.render.scene import RenderError, Scene, freeze
from brdffit.render.vec import V, barrier, where_tuple
from brdffit.terms import fresnel

F32 = jnp.float32
REPLICA_SHIFT = 20  # sample number = replica << REPLICA_SHIFT | index in the replica's sequence


@dataclass(frozen=True)
class Settings:
    """depth: bounces of the reflection/refraction recursion; split: follow both glass children (the
    classic tree) or one chosen at random; mis: "power" or "balance"; jitter: sub-pixel jitter (None:
    when spp > 1); seed: random-number seed; spp_per_pass: samples per compiled pass; ray_offset: start
    secondary rays at the Wächter–Binder offset point (False only to demonstrate acne in tests); tile: pixels
    per tile of the compiled pass; env_control_variate: the environment estimate of a lone sphere with the
    irradiance control variate (`brdffit.render.control_variate`; only where it is exact; off by default)."""

    depth: int = 4
    split: bool = True
    mis: str = "power"
    jitter: bool | None = None
    seed: int = 0
    spp_per_pass: int = 8
    ray_offset: bool = True
    tile: int = 4096
    env_control_variate: bool = False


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
        # one shading frame for every BRDF surface of the scene: the sphere's tangent frame when one of them is
        # anisotropic (an isotropic BRDF is the same in any frame about n), else Duff's (`vec.frame`)
        self._tangent_frame = any(getattr(m, "anisotropic", False) for m in surfaces)
        self._has_delta = any(m.is_delta for m in surfaces)
        self._glass_ids = {i: m for i, m in enumerate(surfaces) if m.kind in ("dielectric", "rough-dielectric")}
        self._rough_ids = {i: m for i, m in enumerate(surfaces) if m.kind == "rough-dielectric"}
        self._has_glass = bool(self._glass_ids)
        self._has_smooth_glass = any(m.kind == "dielectric" for m in surfaces)
        env = scene.environment
        self._env = None if env is None or env.is_black else env
        self._env_light = self._env is not None and self._env.samples_light
        self.env_cv = control_variate.applies(scene, self.settings.env_control_variate)
        # the runtime inputs of the compiled pass: per surface (params, sampling α: `Surface.sampling_input`),
        # delta surfaces ((), 1); and the environment map's tables (`Environment.tables`)
        surf_dyn = tuple((() if m.is_delta else m.params, m.sampling_input(self._tangent_frame)) for m in surfaces)
        self.dyn = (surf_dyn, as_jax_tables(env, irradiance=self.env_cv))
        self.structure = (
            tuple(m.structure() for m in surfaces), freeze(scene.geometry), freeze(tuple(scene.lights)),
            scene.environment, scene.background, scene.show_environment, camera, self.width, self.height,
            self.settings,
        )

    # ------------------------------------------------------------ shading of one ray

    def _miss(self, d: V, camera_ray, dyn):
        bg = V.const(self.scene.background)
        env = self.scene.environment
        if env is None:
            return bg
        L = env.radiance(d, dyn[1])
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

    def _direct(self, hit, wo: V, nf: V, rnd, dyn):
        """Direct light at a BRDF surface: lights with shadow rays + the MIS environment estimate (surface i's
        params and sampling α are dyn[0][i], the environment's tables dyn[1]: inputs of the compiled pass). With
        `env_cv` the estimate samples only f − c/π and adds (c/π) E(n) (`brdffit.render.control_variate`)."""
        scene = self.scene
        sdyn, edyn = dyn
        p = hit.p
        fr = vec.tangent_frame(nf) if self._tangent_frame else vec.frame(nf)
        origin = self._spawn(p, nf)
        wo_l = vec.to_local(wo, fr)
        fr, origin, wo_l = barrier((fr, origin, wo_l))
        # one entry per direction: world dir, local dir, scalar weight (already / pdf), RGB, shadow-ray length
        entries = []
        for w, sw, rgb, lp in self._lights_at(p):
            entries.append((w, vec.to_local(w, fr), sw, rgb, F32(np.inf) if lp is None else vec.length(lp - origin)))
        env = self._env
        n_lights = len(entries)
        cv_dirs = control_variate.directions(wo_l, self._tangent_frame) if self.env_cv else []
        if env is not None:
            u = barrier(sobol.step_numbers(rnd))
            a = self._select(hit.surface, {i: sdyn[i][1] for i in self._brdf_ids}, jnp.ones_like(sdyn[0][1]))
            alpha, alpha_y = (a[0], a[1]) if self._tangent_frame else (a, None)  # anisotropic VNDF: (αx, αy)
            wl = [smp.sample_cosine(u[0], u[1]), smp.sample_ggx_vndf(wo_l, alpha, u[2], u[3], alpha_y)]
            ww = [vec.to_world(w, fr) for w in wl]
            if self._env_light:
                ww.append(env.sample_light(u[4], u[5], edyn))
                wl.append(vec.to_local(ww[-1], fr))
            wl, ww = barrier((wl, ww))
            # each direction's radiance and (a map that samples light) its light-sampling density, in one lookup
            looks = [env.radiance_and_pdf(wwi, edyn) if self._env_light else (env.radiance(wwi, edyn), None)
                     for wwi in ww]
            pdfs = [[smp.pdf_cosine(wli), smp.pdf_ggx_vndf(wli, wo_l, alpha, alpha_y)]
                    + ([pl] if self._env_light else []) for wli, (_, pl) in zip(wl, looks, strict=True)]
            mis = barrier(smp.mis_weights(pdfs, self.settings.mis))
            for i, (wwi, wli) in enumerate(zip(ww, wl, strict=True)):
                pii = pdfs[i][i]
                scale = jnp.where(pii > 0, mis[i] / jnp.where(pii > 0, pii, 1.0), 0.0)
                entries.append((wwi, wli, scale, looks[i][0], F32(np.inf)))
        if not entries:
            return vec.ZERO

        def brdf(wl_j):
            f = vec.ZERO
            for i in self._brdf_ids:
                m = scene.surfaces[i]
                fi = m.eval_v(wl_j, wo_l, p if m.texture is not None else None, params=sdyn[i][0])
                f = fi if len(self._brdf_ids) == 1 else vec.where(hit.surface == i, fi, f)
            return f

        # scalar factors (weight · visibility · cosθi) and BRDF values, materialised once (`vec.barrier`)
        scalars, fs = [], []
        for w, wl_j, sw, _, tm in entries:
            vis = self._transmittance(origin, w, tm)
            scalars.append(jnp.where(wl_j.z > 0, vis * sw * wl_j.z, 0.0))
            fs.append(brdf(wl_j))
        cv_fs = [brdf(d) for d in cv_dirs]
        scalars, fs, cv_fs = barrier((scalars, fs, cv_fs))
        total = vec.ZERO
        if self.env_cv:
            f_cv = control_variate.coefficient(cv_fs, vec.dot(nf, hit.n) > 0)  # outside: nothing occludes
            fs = fs[:n_lights] + [f - f_cv for f in fs[n_lights:]]
            total = f_cv * env.irradiance(nf, dyn[1][-1] if self._env_light else None)
        for s_j, f, (_, _, _, rgb, _) in zip(scalars, fs, entries, strict=True):
            total = total + f * rgb * s_j
        return total

    def _lights_at(self, p: V):
        """Per point or directional light at p: (unit direction to it, weight 1/r² or 1, RGB intensity or
        irradiance, its position or None)."""
        out = []
        for light in self.scene.lights:
            if hasattr(light, "position"):
                lp = V.const(light.position)
                v = lp - p
                r2 = vec.dot(v, v)
                out.append((v * jax.lax.rsqrt(r2), 1.0 / r2, V.const(light.intensity), lp))
            else:
                dl = np.asarray(light.direction, np.float64)
                out.append((V.const(dl / np.linalg.norm(dl)), F32(1.0), V.const(light.irradiance), None))
        return out

    def _transmittance(self, origin: V, w: V, t_max):
        """Visibility of a shadow ray from origin along w up to t_max: 1 or 0, or where the scene has glass the
        product of the Fresnel transmittances 1 − F of the dielectric surfaces it crosses (straight through:
        refraction is not followed, so shadows of glass are attenuated, not focused), 0 at any other surface."""
        geom = self.scene.geometry
        if not self._has_glass:
            return (hit_distance(geom, origin, w) >= t_max).astype(F32)
        T = jnp.ones_like(w.x)
        o = origin
        for _ in range(SHADOW_CROSSINGS):
            hit = closest_hit(geom, o, w)
            inside = hit.valid & (hit.t < t_max)
            ior = self._select(hit.surface, {i: F32(m.ior) for i, m in self._glass_ids.items()}, F32(0.0))
            glass = inside & (ior > 0)
            c = vec.dot(w, hit.n)  # > 0: leaving the object
            F = fresnel.dielectric(jnp.abs(c), jnp.where(c < 0, ior, 1.0 / jnp.maximum(ior, 1.0)))
            T = jnp.where(inside, jnp.where(glass, T * (1.0 - F), 0.0), T)
            o = vec.where(inside, offset_v(hit.p, vec.where(c < 0, -hit.n, hit.n)), o)
            t_max = jnp.where(inside, t_max - hit.t, t_max)
        return T

    def _rough_glass(self, hit, wo: V, rnd, dyn):
        """A rough dielectric surface (`brdffit.render.dielectric`, Walter et al. 2007): its next-event estimate
        (point and directional lights; one environment light sample, MIS-weighted against BSDF sampling with
        the power/balance heuristic) and its one child, a BSDF sample (reflection or refraction) with its
        throughput and density (the density weights the child's environment hit by MIS, `_shade`)."""
        scene = self.scene
        rough = self._rough_ids
        alpha = self._select(hit.surface, {i: F32(max(m.roughness, 1e-3)) for i, m in rough.items()}, F32(0.1))
        eta = self._select(hit.surface, {i: F32(m.ior) for i, m in rough.items()}, F32(1.5))
        fr = vec.frame(hit.n)  # the module's frame: +z the geometric outward normal
        wo_l = vec.to_local(wo, fr)
        u = barrier(sobol.step_numbers(rnd))
        wi_l, weight, pdf_b = dielectric.sample(wo_l, alpha, eta, u[2], u[3], u[0])
        wi = vec.to_world(wi_l, fr)
        child = (self._spawn(hit.p, vec.where(wi_l.z >= 0, hit.n, -hit.n)), wi, V(weight, weight, weight), pdf_b)
        # (world dir, scalar weight, RGB, light position or None, light-sampling pdf for MIS or False)
        entries = [(*light, False) for light in self._lights_at(hit.p)]
        env = self._env
        if env is not None and self._env_light:
            w = env.sample_light(u[4], u[5], dyn[1])
            rgb, pl = env.radiance_and_pdf(w, dyn[1])
            entries.append((w, jnp.where(pl > 0, 1.0 / jnp.where(pl > 0, pl, 1.0), 0.0), rgb,
                            None, pl))
        total = vec.ZERO
        for w, sw, rgb, lp, pl in entries:
            wl = vec.to_local(w, fr)
            origin = self._spawn(hit.p, vec.where(wl.z >= 0, hit.n, -hit.n))
            tm = F32(np.inf) if lp is None else vec.length(lp - origin)
            vis = hit_distance(scene.geometry, origin, w) >= tm
            f = dielectric.eval(wl, wo_l, alpha, eta)
            if pl is not False:
                pb = dielectric.pdf(wl, wo_l, alpha, eta)
                sw = sw * smp.mis_weights([[pl, pb]], self.settings.mis)[0]
            total = total + rgb * jnp.where(vis, f * jnp.abs(wl.z) * sw, 0.0)
        return total, child

    def _shade(self, o: V, d: V, rnd, camera_ray, dyn, pdf_in=None):
        """Local contribution of one ray, and its children [(origin, dir, weight, pdf), ...] (reflected first;
        pdf < 0: a delta or camera ray, whose environment hit needs no MIS weight). pdf_in is this ray's."""
        scene = self.scene
        hit = barrier(closest_hit(scene.geometry, o, d))
        valid = hit.valid
        wo = -d
        front = vec.dot(wo, hit.n) >= 0
        nf = vec.where(front, hit.n, -hit.n)
        contrib = vec.ZERO
        if self._brdf_ids:
            is_brdf = self._select(hit.surface, {i: True for i in self._brdf_ids}, False)
            contrib = vec.where(is_brdf & valid, self._direct(hit, wo, nf, rnd, dyn), vec.ZERO)
        miss = self._miss(d, camera_ray, dyn)
        if self._rough_ids and self._env_light and pdf_in is not None:
            # a BSDF-sampled ray from rough glass: MIS against the light sample taken there (`_rough_glass`)
            pl = self._env.light_pdf(d, dyn[1])
            w_b = smp.mis_weights([[pdf_in, pl]], self.settings.mis)[0]
            miss = miss * jnp.where(pdf_in >= 0, w_b, 1.0)
        contrib = vec.where(valid, contrib, miss)
        if not self._has_delta:
            return contrib, []
        cos_f = jnp.abs(vec.dot(wo, nf))
        w_refl, w_refr = vec.ZERO, vec.ZERO
        r_dir = vec.reflect(wo, nf)
        t_dir = r_dir
        o_refl = self._spawn(hit.p, nf)
        pdf_refl = F32(-1.0)
        if self._rough_ids:
            on = valid & self._select(hit.surface, {i: True for i in self._rough_ids}, False)
            local, (co, cd, cw, cp) = self._rough_glass(hit, wo, rnd, dyn)
            contrib = vec.where(on, local, contrib)
            w_refl = vec.where(on, cw, w_refl)
            r_dir = vec.where(on, cd, r_dir)
            o_refl = vec.where(on, co, o_refl)
            pdf_refl = jnp.where(on, cp, pdf_refl)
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
        children = [(o_refl, r_dir, w_refl, pdf_refl)]
        if self._has_smooth_glass:
            children.append((self._spawn(hit.p, -nf), t_dir, w_refr, F32(-1.0)))
        return contrib, children

    def _radiance(self, o: V, d: V, pk, s, dyn):
        """Radiance along one camera ray for pixel key pk and sample number s: the ray tree walked depth-first."""
        if not self._has_delta:
            return self._shade(o, d, (pk, s, jnp.uint32(0)), jnp.bool_(True), dyn)[0]
        depth = self.settings.depth
        split = self.settings.split and self._has_smooth_glass
        cap = depth + 2 if split else 1
        empty = (V.const(0.0), V.const((0.0, 0.0, 1.0)), V.const(0.0), F32(-1.0), jnp.int32(0))
        stack = [(o, d, V.const(1.0), F32(-1.0), jnp.int32(0))] + [empty] * (cap - 1)
        stack = [
            tuple(
                jnp.asarray(x, F32) if not isinstance(x, V) else V(*(jnp.asarray(c, F32) for c in x))
                for x in e[:4]
            )
            + (jnp.asarray(e[4], jnp.int32),)
            for e in stack
        ]

        def push(stack, entry, mask):
            new = [where_tuple(mask, entry, stack[0])]
            new += [where_tuple(mask, stack[i - 1], stack[i]) for i in range(1, len(stack))]
            return new

        def body(carry):
            stack, sp, step, total = carry
            eo, ed, ew, ep, lvl = stack[0]
            stack = stack[1:] + [stack[-1]]
            sp = sp - 1
            contrib, children = self._shade(eo, ed, (pk, s, step), lvl == 0, dyn, ep)
            total = total + ew * contrib
            deeper = lvl < depth
            if split:
                for co, cd, cw, cp in reversed(children):  # reflected child ends on top
                    mask = deeper & (cw.max() > 0)
                    stack = push(stack, (co, cd, ew * cw, cp, lvl + 1), mask)
                    sp = sp + mask.astype(jnp.int32)
            else:
                (ro, rd, rw, rp), *rest = children
                cp = rp
                if rest:
                    to_, td, tw, tp = rest[0]
                    lr, lt = vec.luminance(rw), vec.luminance(tw)
                    pr = jnp.where(lr + lt > 0, lr / jnp.where(lr + lt > 0, lr + lt, 1.0), 1.0)
                    take_r = sobol.sample_1d(pk, s, sobol.DIMS_PER_STEP * step + 1) < pr
                    co = vec.where(take_r, ro, to_)
                    cd = vec.where(take_r, rd, td)
                    cw = vec.where(
                        take_r, rw * (1.0 / jnp.maximum(pr, 1e-8)), tw * (1.0 / jnp.maximum(1 - pr, 1e-8))
                    )
                    cp = jnp.where(take_r, rp, tp)
                else:
                    co, cd, cw = ro, rd, rw
                mask = deeper & (cw.max() > 0)
                stack = push(stack, (co, cd, ew * cw, cp, lvl + 1), mask)
                sp = sp + mask.astype(jnp.int32)
            return stack, sp, step + 1, total

        carry = (stack, jnp.int32(1), jnp.uint32(0), vec.ZERO)
        carry = jax.lax.while_loop(lambda c: c[1] > 0, body, carry)
        return carry[3]

    def _eye(self, pix, s, jitter: bool):
        """Pixel key, sample index and eye ray (o, d) of pixel `pix`'s sample number s."""
        # sample numbers s = replica << REPLICA_SHIFT | index: each replica is its own randomisation (scramble) of
        # the sequence (the independent estimates of `render_converged`'s error); plain renders use replica 0
        pk = smp.key(self.settings.seed, pix, s >> REPLICA_SHIFT)
        s = s & jnp.uint32((1 << REPLICA_SHIFT) - 1)
        jit = sobol.jitter(pk, s) if jitter else None
        x, y = coords_of(pix, self.width, self.height, jit)
        o, d = self.camera.ray(x, y)
        return pk, s, o, d

    # ------------------------------------------------------------ passes

    def _pass_fn(self, n: int, jitter: bool):
        """The pass: n samples for every pixel, summed. Pixels are processed in tiles of `tile` pixels (a
        fori_loop over tiles, vmapped over the pixels of a tile); where it is known in advance which pixels cannot
        see geometry, they come last and get the environment alone (`brdffit.render.tiles`)."""
        npix = self.width * self.height
        tile = min(self.settings.tile, npix)
        order = tiles.pixel_order(self.camera, self.scene.geometry, self.width, self.height, tile)

        def run(start, dyn):
            eye = jax.vmap(lambda p, s: self._eye(p, s, jitter), in_axes=(0, None), out_axes=(0, None, 0, 0))
            shade = jax.vmap(lambda pk, s, o, d: self._radiance(o, d, pk, s, dyn), in_axes=(0, None, 0, 0))

            def background(pk, s, o, d):  # what `_shade` gives a missed eye ray
                return V(*(jnp.broadcast_to(jnp.asarray(c, F32), d.x.shape) for c in self._miss(d, True, dyn)))

            return tiles.summed_pass(eye, shade, background, start, n, npix, tile, order)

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
                callback((j + 1) * n, self.image(acc / ((j + 1) * n)))
        return self.image(acc / spp)

    def image(self, flat):
        """A pass's flat (pixels, 3) sums as the (H, W, 3) float32 image."""
        return np.asarray(flat, np.float32).reshape(self.height, self.width, 3)

    def trace_rays(self, o, d, sample: int = 0) -> np.ndarray:
        """Radiance (N, 3) along given world rays (o, d: (N, 3)) — the same recursion as for eye rays."""
        o = jnp.asarray(o, F32).reshape(-1, 3)
        d = jnp.asarray(d, F32).reshape(-1, 3)
        d = d / jnp.linalg.norm(d, axis=-1, keepdims=True)
        idx = jnp.arange(o.shape[0], dtype=jnp.uint32)

        dyn = self.dyn

        def one(a, b, i):
            return self._radiance(V.of(a), V.of(b), smp.key(self.settings.seed, i), jnp.uint32(sample), dyn).array()

        return np.asarray(jax.jit(jax.vmap(one))(o, d, idx))


#: Compiled passes by (renderer structure, samples per pass, jitter), least recently used last out: a scene whose
#: surfaces differ only in params and sampling α (every fit of one model, every NBRDF network on the sphere)
#: reuses the compiled program (XLA compilation is ~2 s of a 0.05 s sphere render).
_PASSES: collections.OrderedDict = collections.OrderedDict()
PASS_CACHE_SIZE = 64


SHADOW_CROSSINGS = 3  # surfaces a shadow ray tests: in and out of one glass sphere, then the next counts as opaque


def render(
    scene: Scene, camera, width: int, height: int | None = None, spp: int = 1, **settings
) -> np.ndarray:
    """Render a scene: linear RGB float32 (H, W, 3). Keyword settings as in `Settings`."""
    return Renderer(scene, camera, width, height, Settings(**settings)).render(spp)
