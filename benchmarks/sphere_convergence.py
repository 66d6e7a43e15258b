"""The report's converged spheres with and without the irradiance control variate (docs/rendering.md,
"Environment lighting of a lone sphere"): samples per pixel, estimated noise and render seconds to converge,
one after the other in one process (each pass compiled first, its compilation not timed), and the relative
difference of the two images' means over the sphere.

Spheres: 256², the studio lighting, `compare.TARGET_NOISE` and `compare.SPHERE_MAX_SPP` as the report renders
them — a Lambertian sphere, the synthetic materials' measured references and the committed reports/synthetic
fits of the report's shown models.

    python benchmarks/sphere_convergence.py [--size 256] [--materials chalk,black-glossy,silver-gtr,felt-retro]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256, help="pixels per sphere side")
    ap.add_argument("--materials", default="chalk,black-glossy,silver-gtr,felt-retro",
                    help="synthetic materials (comma-separated): the reference and the report's shown fits")
    a = ap.parse_args(argv)

    from brdffit.data.sources import load_materials
    from brdffit.render import compare
    from brdffit.render.presets import sphere_camera, sphere_scene
    from brdffit.render.progressive import render_converged
    from brdffit.render.scene import from_measured, from_model, from_result
    from brdffit.render.trace import Renderer, Settings

    recs = [json.loads(line) for line in open(HERE.parent / "reports" / "synthetic" / "params.jsonl")]
    cases = [("lambert kd 0.8", from_model("lambert", {"kd": [0.8, 0.8, 0.8]}))]
    for name in a.materials.split(","):
        cases.append((f"{name} reference", from_measured(load_materials(f"synthetic:{name}")[0])))
        for model in ("lafortune", "ggx", "ggx2", "he"):
            rec = next((r for r in recs if r["material"] == name and r["model"] == model), None)
            if rec is not None:
                cases.append((f"{name} {model}", from_result(rec)))
    mask = compare.sphere_mask(a.size)
    print(f"{'sphere':28s} {'spp off':>7s} {'on':>5s} {'noise off':>9s} {'on':>7s} {'s off':>7s} {'on':>6s} "
          f"{'ratio':>6s} {'Δmean':>9s}", flush=True)
    tot = {False: 0.0, True: 0.0}
    for label, surface in cases:
        out = {}
        for cv in (False, True):
            r = Renderer(sphere_scene(surface, "studio"), sphere_camera(), a.size, a.size,
                         Settings(env_control_variate=cv))
            r.compile(compare.SPHERE_MAX_SPP)
            t0 = time.perf_counter()
            img, info = render_converged(r, compare.TARGET_NOISE, max_spp=compare.SPHERE_MAX_SPP, mask=mask)
            out[cv] = (img[mask].astype(np.float64), info, time.perf_counter() - t0)
            tot[cv] += out[cv][2]
        (a0, i0, t0_), (a1, i1, t1_) = out[False], out[True]
        print(f"{label:28s} {i0['spp']:7d} {i1['spp']:5d} {i0['noise']:9.4f} {i1['noise']:7.4f} {t0_:7.2f} "
              f"{t1_:6.2f} {t0_ / t1_:5.2f}× {a1.mean() / a0.mean() - 1:+9.1e}", flush=True)
    print(f"{'all':28s} {'':7s} {'':5s} {'':9s} {'':7s} {tot[False]:7.2f} {tot[True]:6.2f} "
          f"{tot[False] / tot[True]:5.2f}×")


if __name__ == "__main__":
    main()
