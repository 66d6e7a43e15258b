"""The tracer's two ways of shading a BRDF, timed against each other in one run: the scalar replay
(`brdffit.render.scalarize`: the model traced once per ray and replayed on separate x, y, z scalars) and plain
(N, 3) arrays — per model, the compile time of the first pass and the seconds of the next --spp samples.

The replay is the default for small closed-form models (it avoids XLA's slow size-3 minor axis); a shader whose
replay would exceed `scalarize.MAX_SCALAR_OPS` scalar operations (GTR's 96-node Λ quadrature) is shaded on
arrays. This benchmark shows both sides of that cap.

    python benchmarks/scalar_replay.py [--size 128] [--spp 16] [--lighting studio] [--model NAME ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import brdffit  # noqa: F401
from brdffit.render import scalarize, scene
from brdffit.render.presets import sphere_camera, sphere_scene
from brdffit.render.scene import from_model
from brdffit.render.trace import Renderer

MODELS = ("ggx", "disney", "microfacet:gtr:smith-correlated:schlick")


def _time(model: str, replay: bool, size: int, spp: int, lighting: str):
    cap = scalarize.MAX_SCALAR_OPS
    scalarize.MAX_SCALAR_OPS = 10**9 if replay else 0  # replay everything / nothing (read when the pass traces)
    try:
        surface = from_model(model)
        r = Renderer(sphere_scene(surface, lighting), sphere_camera(), size, size)
        t0 = time.perf_counter()
        r.render(1)
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        r.render(spp)
        return surface._scalar_brdf, first, time.perf_counter() - t0
    finally:
        scalarize.MAX_SCALAR_OPS = cap


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--lighting", default="studio")
    ap.add_argument("--model", action="append", help="models (default: ggx, disney, microfacet:gtr)")
    ap.add_argument("--one", nargs=2, metavar=("MODEL", "REPLAY"), help=argparse.SUPPRESS)  # a child run
    args = ap.parse_args()
    if args.one:  # one (model, path) in a fresh process: no compiled pass or scalarizability is cached
        model, replay = args.one[0], args.one[1] == "1"
        default = "scalar" if from_model(model)._scalar_brdf else "arrays"  # the cap as shipped
        scene._scalarizable.cache_clear()
        used, first, run = _time(model, replay, args.size, args.spp, args.lighting)
        print(json.dumps({"used": "scalar" if used else "arrays", "first": first, "run": run, "default": default}))
        return
    print(f"{args.size}² sphere, {args.lighting} lighting; first pass (1 spp, compilation included) and "
          f"{args.spp} spp after it, each (model, path) in a fresh process; MAX_SCALAR_OPS = "
          f"{scalarize.MAX_SCALAR_OPS}")
    print(f"{'model':42s} {'path':7s} {'first s':>8s} {'spp s':>8s}")
    for model in args.model or MODELS:
        rows = {}
        for replay in (True, False):
            cmd = [sys.executable, __file__, "--one", model, "1" if replay else "0", "--size", str(args.size),
                   "--spp", str(args.spp), "--lighting", args.lighting]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
            rows[replay] = json.loads(out)
            r = rows[replay]
            print(f"{model:42s} {r['used']:7s} {r['first']:8.2f} {r['run']:8.2f}", flush=True)
        s, a = rows[True], rows[False]
        print(f"{'':42s} arrays/scalar: first {a['first'] / s['first']:.2f}x, {args.spp} spp "
              f"{a['run'] / s['run']:.2f}x; default path: {s['default']}")


if __name__ == "__main__":
    main()
