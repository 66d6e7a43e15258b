"""Render speed and quality: brdffit's JAX ray tracer against Mitsuba 3 (`scalar_rgb` and the fast CPU variant
`llvm_ad_rgb`), per sample and at equal quality.

The scene in all three (the look of the report's spheres): one GGX rough-conductor sphere (α = 0.2, Smith
separable shadowing, visible-normal sampling, exact conductor Fresnel with a gold-like RGB n + ik) at the origin
under the built-in studio environment map (`brdffit.render.environment.studio`, handed to Mitsuba's `envmap` as
the same bitmap) and a point key light, a 30° perspective camera, box pixel filter, direct illumination only.

Per pixel sample brdffit traces the eye ray, one shadow ray to the point light, and three environment samples
(cosine, GGX lobe, map; MIS power heuristic) with shadow rays, on padded Owen-scrambled Sobol' numbers;
Mitsuba's `direct` integrator takes one emitter sample and one BSDF sample (MIS) with its `independent` and
its low-discrepancy `ldsampler` samplers (both reported; the better one is used for the equal-quality ratio).

1. Speed per sample: the best of --repeat renders of --size² at --spp samples; brdffit's compile time apart.
2. Quality (at --quality-size²): a reference image (the mean of two Mitsuba llvm `ldsampler` renders of
   --ref-spp with different seeds; its own noise, from their difference, is taken out of every RMSE), each
   renderer's relative RMSE against it over the sphere's pixels at increasing sample counts, and brdffit's
   default converged render (`progressive.render_converged`, TARGET_NOISE). The time Mitsuba needs for brdffit's
   RMSE is interpolated on its measured RMSE(spp) curve (log-log) times its measured seconds per sample.
3. Agreement: the mean over the sphere of brdffit's converged image and of the reference, and a PNG of their
   difference (--diff-png) to look at for structure.

    python benchmarks/render_speed.py [--size 512] [--spp 16] [--quality-size 256] [--ref-spp 16384] [--repeat 2]
                                      [--diff-png out.png] [--speed-only]

llvm_ad_rgb needs a system libLLVM (e.g. Debian's `libllvm19`); DRJIT_LIBLLVM_PATH is set from
/usr/lib/*/libLLVM*.so* when unset, and the llvm rows are skipped (with the reason) when none loads.
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import time

import numpy as np

ETA = (0.2, 0.45, 1.5)
K = (3.6, 2.4, 1.9)
ALPHA = 0.2
EYE = (0.0, 0.0, 4.5)
FOV = 30.0


def _scene_parts():
    from brdffit.render import environment
    from brdffit.render.presets import key_light

    env = environment.studio()
    return env, key_light(env)


def brdffit_renderer(size: int):
    from brdffit.models.microfacet import make_microfacet
    from brdffit.render.camera import PerspectiveCamera
    from brdffit.render.scene import Scene, Sphere, from_model
    from brdffit.render.trace import Renderer

    env, light = _scene_parts()
    model = make_microfacet("ggx", "smith-separable", "conductor", name="bench-ggx-conductor")
    surface = from_model(model, {"alpha": ALPHA, "eta": list(ETA), "k": list(K), "ks": [1.0, 1.0, 1.0]})
    scene = Scene([Sphere((0.0, 0.0, 0.0), 1.0, surface)], [light], env)
    cam = PerspectiveCamera.look_at(EYE, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), FOV)
    return Renderer(scene, cam, size, size)


def find_libllvm() -> str | None:
    """DRJIT_LIBLLVM_PATH, else the newest /usr/lib/*/libLLVM*.so* (None: none)."""
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return os.environ["DRJIT_LIBLLVM_PATH"]
    found = glob.glob("/usr/lib/*/libLLVM*.so*") + glob.glob("/usr/lib/llvm-*/lib/libLLVM*.so*")
    version = lambda p: int(m.group(1)) if (m := re.search(r"LLVM-?(\d+)", p)) else 0  # noqa: E731
    found = sorted((p for p in found if version(p) >= 16), key=version)
    return found[-1] if found else None


def mitsuba_scene(mi, size: int, sampler: str):
    env, light = _scene_parts()
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 1},
        "sensor": {
            "type": "perspective", "fov": FOV,
            "to_world": mi.ScalarTransform4f().look_at(origin=list(EYE), target=[0, 0, 0], up=[0, 1, 0]),
            "sampler": {"type": sampler, "sample_count": 16},
            "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
        },
        "sphere": {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "bsdf": {
            "type": "roughconductor", "distribution": "ggx", "alpha": ALPHA, "sample_visible": True,
            "eta": {"type": "rgb", "value": list(ETA)}, "k": {"type": "rgb", "value": list(K)}}},
        "light": {"type": "point", "position": list(light.position),
                  "intensity": {"type": "rgb", "value": list(light.intensity)}},
        "env": {"type": "envmap", "bitmap": mi.Bitmap(np.array(env.image))},
    })


def timed(fn, repeat: int):
    best = None
    out = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        t = (time.perf_counter() - t0, time.process_time() - c0)
        best = t if best is None or t[0] < best[0] else best
    return out, best


def mitsuba_render(mi, scene, spp: int, seed: int = 0):
    return np.array(mi.render(scene, spp=spp, seed=seed), np.float64)[..., :3]


def rel_rmse(img, ref, mask):
    return float(np.sqrt(np.mean((img[mask] - ref[mask]) ** 2)) / ref[mask].mean())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel of the per-sample timing")
    ap.add_argument("--quality-size", type=int, default=256, help="image size of the equal-quality part")
    ap.add_argument("--ref-spp", type=int, default=16384,
                    help="samples per pixel of each of the two llvm ldsampler references")
    ap.add_argument("--repeat", type=int, default=2, help="timed renders per renderer (the best is reported)")
    ap.add_argument("--diff-png", default=None, help="write |brdffit − reference| (×10, sRGB) as a PNG here")
    ap.add_argument("--speed-only", action="store_true", help="only part 1 (speed per sample)")
    a = ap.parse_args(argv)
    import mitsuba as mi

    from brdffit.render.compare import sphere_mask
    from brdffit.render.progressive import TARGET_NOISE, render_converged

    size, spp = a.size, a.spp
    n = size * size
    print(f"scene: GGX conductor sphere, studio map + key light, {size}x{size}, {os.cpu_count()} CPUs")

    # ---- 1. per sample
    r = brdffit_renderer(size)
    compile_s = r.compile(spp)
    img_b, (t_b, c_b) = timed(lambda: r.render(spp), a.repeat)
    rows = [("brdffit", t_b, c_b, f"compile {compile_s:.2f} s, once per scene structure and size")]
    mi.set_variant("scalar_rgb")
    sc = mitsuba_scene(mi, size, "independent")
    _, (t_s, c_s) = timed(lambda: mitsuba_render(mi, sc, spp), a.repeat)
    rows.append(("mitsuba scalar_rgb", t_s, c_s, "direct, independent"))
    llvm = find_libllvm()
    llvm_ok, why = False, "no libLLVM ≥ 16 found (install e.g. Debian's libllvm19)"
    if llvm:
        os.environ["DRJIT_LIBLLVM_PATH"] = llvm
        try:
            mi.set_variant("llvm_ad_rgb")
            llvm_ok = True
        except Exception as e:  # pragma: no cover - depends on the machine
            why = f"llvm_ad_rgb does not load with {llvm}: {e}"
    if llvm_ok:
        for sampler in ("independent", "ldsampler"):
            scl = mitsuba_scene(mi, size, sampler)
            mitsuba_render(mi, scl, spp)  # JIT warm-up (kernels are cached per sample count)
            _, (t_l, c_l) = timed(lambda scl=scl: mitsuba_render(mi, scl, spp), a.repeat)
            rows.append((f"mitsuba llvm_ad_rgb ({sampler})", t_l, c_l, f"direct, {sampler}, JIT warm"))
    print(f"\n1. speed per sample (best of {a.repeat})")
    print(f"   {'renderer':34s} {'wall s':>8s} {'CPU s':>8s} {'ns/sample':>10s}")
    for name, t, c, note in rows:
        print(f"   {name:34s} {t:8.3f} {c:8.3f} {t / (n * spp) * 1e9:10.1f}   {note}")
    for name, t, _, _ in rows[1:]:
        print(f"   per sample: {name} / brdffit = {t / t_b:.2f}x  (brdffit / it = {t_b / t:.2f}x)")
    if not llvm_ok:
        print(f"   llvm_ad_rgb skipped: {why}")
        return
    if a.speed_only:
        return

    # ---- 2. quality: reference, RMSE curves, brdffit converged, Mitsuba's time at brdffit's RMSE
    qs = a.quality_size
    qmask = sphere_mask(qs)
    rq = brdffit_renderer(qs)
    ref_scene = mitsuba_scene(mi, qs, "ldsampler")
    t0 = time.perf_counter()
    ref1 = mitsuba_render(mi, ref_scene, a.ref_spp, seed=101)
    ref2 = mitsuba_render(mi, ref_scene, a.ref_spp, seed=202)
    t_ref = time.perf_counter() - t0
    ref = 0.5 * (ref1 + ref2)
    # the reference's own noise (relative RMSE of the mean of the two), from their difference
    ref_noise = 0.5 * rel_rmse(ref1, ref2, qmask) * ref2[qmask].mean() / ref[qmask].mean()

    def err(img):  # relative RMSE against the reference with the reference's own noise taken out
        return float(np.sqrt(max(rel_rmse(img, ref, qmask) ** 2 - ref_noise**2, 0.0)))

    print(f"\n2. quality at {qs}x{qs} against the reference (llvm ldsampler, 2 x {a.ref_spp} spp, {t_ref:.1f} s; "
          f"its own noise {ref_noise:.4f}, taken out of every RMSE below)")
    curve_b = []
    for s in (16, 64, 256):
        rq.compile(s)
        img, (t, _) = timed(lambda s=s: rq.render(s), 1)
        curve_b.append((s, t, err(img)))
    conv, info = render_converged(rq, TARGET_NOISE, mask=qmask)
    e_conv = err(conv)
    print(f"   {'renderer':28s} {'spp':>6s} {'seconds':>8s} {'rel.RMSE':>9s}")
    for s, t, e in curve_b:
        print(f"   {'brdffit':28s} {s:6d} {t:8.3f} {e:9.4f}")
    print(f"   {'brdffit converged':28s} {info['spp']:6d} {info['seconds']:8.3f} {e_conv:9.4f}   "
          f"(its noise estimate {info['noise']:.4f})")
    best = None
    for sampler in ("independent", "ldsampler"):
        scl = mitsuba_scene(mi, qs, sampler)
        curve = []
        for s in (16, 64, 256, 1024):
            mitsuba_render(mi, scl, s)  # warm-up of this sample count's kernel
            img, (t, _) = timed(lambda s=s, scl=scl: mitsuba_render(mi, scl, s), 1)
            curve.append((s, t, err(img)))
        for s, t, e in curve:
            print(f"   {'mitsuba llvm ' + sampler:28s} {s:6d} {t:8.3f} {e:9.4f}")
        # spp at brdffit's converged RMSE: log-log interpolation on the two points around it (or the last two)
        k = next((i for i in range(1, len(curve)) if curve[i][2] <= e_conv), len(curve) - 1)
        (s1, _, e1), (s2, t2, e2) = curve[k - 1], curve[k]
        slope = np.log(e2 / e1) / np.log(s2 / s1)
        need = s2 * (e_conv / e2) ** (1.0 / slope)
        t_need = t2 / s2 * need
        print(f"   mitsuba llvm {sampler}: RMSE ∝ spp^{slope:.2f} there; {need:.0f} spp ≈ {t_need:.2f} s for "
              f"brdffit's converged RMSE {e_conv:.4f}")
        if best is None or t_need < best[1]:
            best = (sampler, t_need, need)
    print(f"   equal quality: mitsuba llvm ({best[0]}) {best[1]:.2f} s / brdffit {info['seconds']:.2f} s = "
          f"{best[1] / info['seconds']:.2f}x (>= 1: brdffit is faster at equal RMSE)")

    # ---- 3. agreement
    mb, mr = conv[qmask].mean(), ref[qmask].mean()
    print(f"\n3. agreement: mean over the sphere brdffit {mb:.5f}, reference {mr:.5f} "
          f"(relative difference {(mb - mr) / mr:+.3%})")
    if a.diff_png:
        from brdffit.render import image

        signed = (conv - ref).mean(-1) * qmask / max(mr, 1e-9)
        rgb = np.stack([np.clip(10 * signed, 0, 1), np.zeros_like(signed), np.clip(-10 * signed, 0, 1)], -1)
        image.save_png(a.diff_png, np.concatenate([image.to_display(conv, image.auto_exposure(ref, qmask)),
                                                   image.to_display(ref, image.auto_exposure(ref, qmask)),
                                                   image.srgb_encode(rgb)], axis=1))
        print(f"   wrote {a.diff_png}: brdffit | reference | (brdffit − reference) × 10 / mean (red +, blue −)")


if __name__ == "__main__":
    main()
