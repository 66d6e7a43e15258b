"""Render speed: brdffit's JAX ray tracer against Mitsuba 3 (`scalar_rgb`, `direct` integrator).

The same scene in both: one GGX rough-conductor sphere (α = 0.2, Smith separable shadowing, exact
conductor Fresnel with a gold-like RGB n + ik) at the origin, a point light and a constant environment,
a 30° perspective camera, 512×512, the same samples per pixel, box pixel filter, direct illumination only.

Per pixel sample, brdffit traces the eye ray, one shadow ray to the point light, and two environment samples
(cosine and GGX-lobe, MIS power heuristic) with shadow rays; Mitsuba's `direct` integrator takes one emitter
sample (point light or environment) and one BSDF sample (MIS). brdffit's compile time is reported separately
(XLA compiles once per scene and image size); the Mitsuba number is its render call (scene loading apart).
Both may use every core of the machine (XLA's CPU backend mostly runs the pass on one thread). Prints
wall and CPU times (the best of --repeat renders; on a shared machine the CPU-time ratio is the steadier
one), the ratios, and the relative difference of the two images' mean (a cross-check that the scene is
the same).

    python benchmarks/render_speed.py [--size 512] [--spp 16] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

ETA = (0.2, 0.45, 1.5)
K = (3.6, 2.4, 1.9)
ALPHA = 0.2
LIGHT_POS = (-3.0, 4.0, 5.0)
LIGHT_I = (150.0, 150.0, 150.0)
ENV = 0.5
EYE = (0.0, 0.0, 4.5)
FOV = 30.0


def brdffit_render(size: int, spp: int, repeat: int):

    from brdffit.models.microfacet import make_microfacet
    from brdffit.render import environment
    from brdffit.render.camera import PerspectiveCamera
    from brdffit.render.scene import PointLight, Scene, Sphere, from_model
    from brdffit.render.trace import Renderer

    model = make_microfacet("ggx", "smith-separable", "conductor", name="bench-ggx-conductor")
    surface = from_model(model, {"alpha": ALPHA, "eta": list(ETA), "k": list(K), "ks": [1.0, 1.0, 1.0]})
    scene = Scene(
        [Sphere((0.0, 0.0, 0.0), 1.0, surface)], [PointLight(LIGHT_POS, LIGHT_I)], environment.constant(ENV)
    )
    cam = PerspectiveCamera.look_at(EYE, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), FOV)
    r = Renderer(scene, cam, size, size, spp_per_pass=min(spp, 4))
    compile_s = r.compile(spp)
    times = []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        img = r.render(spp)
        times.append((time.perf_counter() - t0, time.process_time() - c0))
    return img, compile_s, min(times)


def mitsuba_render(size: int, spp: int, repeat: int):
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    t0 = time.perf_counter()
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 1},
            "sensor": {
                "type": "perspective",
                "fov": FOV,
                "to_world": mi.ScalarTransform4f().look_at(origin=list(EYE), target=[0, 0, 0], up=[0, 1, 0]),
                "sampler": {"type": "independent", "sample_count": spp},
                "film": {
                    "type": "hdrfilm",
                    "width": size,
                    "height": size,
                    "rfilter": {"type": "box"},
                    "pixel_format": "rgb",
                },
            },
            "sphere": {
                "type": "sphere",
                "center": [0.0, 0.0, 0.0],
                "radius": 1.0,
                "bsdf": {
                    "type": "roughconductor",
                    "distribution": "ggx",
                    "alpha": ALPHA,
                    "eta": {"type": "rgb", "value": list(ETA)},
                    "k": {"type": "rgb", "value": list(K)},
                },
            },
            "light": {
                "type": "point",
                "position": list(LIGHT_POS),
                "intensity": {"type": "rgb", "value": list(LIGHT_I)},
            },
            "env": {"type": "constant", "radiance": {"type": "rgb", "value": [ENV, ENV, ENV]}},
        }
    )
    load_s = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        img = np.array(mi.render(scene, spp=spp))
        times.append((time.perf_counter() - t0, time.process_time() - c0))
    return img[..., :3], load_s, min(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=2, help="timed renders per renderer (the best is reported)")
    ap.add_argument("--save", default=None, help="write both HDR images to this .npz")
    a = ap.parse_args(argv)
    img_b, compile_s, (t_b, c_b) = brdffit_render(a.size, a.spp, a.repeat)
    img_m, load_s, (t_m, c_m) = mitsuba_render(a.size, a.spp, a.repeat)
    sphere = np.linalg.norm(img_m - ENV, axis=-1) > 1e-3  # pixels not showing the bare environment
    mean_b, mean_m = img_b[sphere].mean(), img_m[sphere].mean()
    print(
        f"scene: GGX conductor sphere, point light + constant environment, {a.size}x{a.size}, {a.spp} spp, "
        f"{os.cpu_count()} CPUs"
    )
    print(
        f"brdffit : render {t_b:.3f} s wall, {c_b:.3f} s CPU  (compile {compile_s:.2f} s, once per scene/size)"
    )
    print(
        f"mitsuba : render {t_m:.3f} s wall, {c_m:.3f} s CPU  (scene load {load_s:.3f} s)   scalar_rgb, direct"
    )
    print(
        f"ratio   : mitsuba / brdffit = {t_m / t_b:.2f}x wall, {c_m / c_b:.2f}x CPU time "
        "(>= 1 means brdffit is at least as fast)"
    )
    print(
        f"check   : mean sphere radiance brdffit {mean_b:.4f}, mitsuba {mean_m:.4f} "
        f"(relative difference {abs(mean_b - mean_m) / mean_m:.2%})"
    )
    if a.save:
        np.savez(a.save, brdffit=img_b, mitsuba=img_m)


if __name__ == "__main__":
    main()
