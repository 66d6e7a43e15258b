"""The render pass with and without the pixels that cannot see a sphere left to the environment
(`brdffit.render.tiles`), interleaved in one process: the same pass compiled both ways, seconds per sample,
and whether the images are identical.

Scenes: the render_speed benchmark scene (512²) and the report's 256² studio sphere of synthetic chalk — its
measured reference and the committed reports/synthetic fits of lafortune and he.

    python benchmarks/render_tiles.py [--reps 8]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=8, help="timed rounds per variant (the best is reported)")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    import render_speed

    from brdffit.data.sources import load_materials
    from brdffit.render import tiles
    from brdffit.render.presets import sphere_camera, sphere_scene
    from brdffit.render.scene import from_measured, from_result
    from brdffit.render.trace import Renderer

    recs = [json.loads(line) for line in open(HERE.parent / "reports" / "synthetic" / "params.jsonl")]
    fit = lambda model: from_result(next(r for r in recs if r["material"] == "chalk" and r["model"] == model))  # noqa: E731
    chalk = load_materials("synthetic:chalk")[0]
    sphere = lambda surface: Renderer(sphere_scene(surface, "studio"), sphere_camera(), 256, 256)  # noqa: E731
    cases = [("benchmark scene 512²", render_speed.brdffit_renderer(512)),
             ("chalk reference 256²", sphere(from_measured(chalk))),
             ("chalk lafortune 256²", sphere(fit("lafortune"))), ("chalk he 256²", sphere(fit("he")))]
    real = tiles.pixel_order
    print(f"{'scene':24s} {'every pixel':>14s} {'background left':>16s} {'ratio':>6s}  identical")
    for label, r in cases:
        fns = {}
        for v in ("raster", "tiles"):
            tiles.pixel_order = real if v == "tiles" else (lambda *args: None)
            fns[v] = jax.jit(r._pass_fn(8, True)).lower(jnp.uint32(0), r.dyn).compile()
        tiles.pixel_order = real
        best, outs = {v: np.inf for v in fns}, {}
        for _ in range(a.reps):
            for v, fn in fns.items():
                t0 = time.perf_counter()
                acc = sum(fn(jnp.uint32(8 * j), r.dyn) for j in range(4))
                outs[v] = np.asarray(acc)
                best[v] = min(best[v], time.perf_counter() - t0)
        ns = {v: best[v] / (r.width * r.height * 32) * 1e9 for v in best}
        ratio = best["raster"] / best["tiles"]
        print(f"{label:24s} {ns['raster']:8.0f} ns/spl {ns['tiles']:10.0f} ns/spl {ratio:5.2f}x"
              f"  {np.array_equal(outs['raster'], outs['tiles'])}", flush=True)


if __name__ == "__main__":
    main()
