"""Per-fit seconds of the fitter alone, for A/B comparisons of two checkouts, or of two settings, on one machine
state.

Samples each material once (the embedded synthetic bank, or NBRDF materials of the shared data with `--nbrdf`),
compiles each model's fit on the first, then times `brdffit.fit.fit_sampled` per material with the default
`FitConfig()` and prints each fit's seconds, LM steps and Ngan error, and per model the sum and the median.
Runs against whichever brdffit is on the path, old commits included (`enable_x64` is called only where it
exists), so that

    PYTHONPATH=/path/to/old/checkout python benchmarks/fit_per_material.py
    PYTHONPATH=. python benchmarks/fit_per_material.py

run back to back compare the code, not the machine (benchmarks/RESULTS.md, "The README main job"). With
`--full-set-dtol off` the full-set runs stop by the ftol/xtol rule alone (`brdffit.fit.engine.FULL_SET_DTOL`
unset, docs/fitting.md "Termination"); alternate the two settings (off, on, off, on), one process each, so that
the machine's drift falls on both:

    python benchmarks/fit_per_material.py he --nbrdf alum-bronze,blue-acrylic --full-set-dtol off --json off.json

`--strides 1x2x2,1x4x8` fits with those full and coarse strides instead (the report's subset polish of the costly
models, `brdffit.report.build.model_configs`); `--metric low-e2` times Löw E2 fits (each the Ngan fit, then the E2
stage from it) instead of Ngan fits.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace
from pathlib import Path

import brdffit


def _materials(nbrdf: str | None):
    from brdffit.data.sources import load_materials

    if nbrdf is None:
        return load_materials(["synthetic:all"])
    from brdffit.data import SHARED_DATA_MISSING, shared_data_dir

    shared = shared_data_dir()
    if shared is None:
        raise SystemExit(SHARED_DATA_MISSING)
    return load_materials([str(shared / "merl_nbrdf" / f"{name}.h5") for name in nbrdf.split(",")])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=["ward", "ggx", "cook-torrance", "ggx2"])
    ap.add_argument("--nbrdf", metavar="NAME,NAME,...", help="NBRDF materials of the shared data folder instead of "
                    "the synthetic bank")
    ap.add_argument("--full-set-dtol", choices=("on", "off"), default="on",
                    help="off: the full-set runs without the decrement stop (engine.FULL_SET_DTOL = None)")
    ap.add_argument("--json", metavar="OUT", help="write every fit's seconds, steps and Ngan error to OUT as it goes")
    ap.add_argument("--strides", metavar="FULL,COARSE", help="the config's full and coarse strides instead of the "
                    "default (1, 1, 1) and (1, 3, 6), e.g. 1x2x2,1x4x8 (the report's subset polish of the costly "
                    "models); the error printed is then on the full stride's set")
    ap.add_argument("--metric", default="ngan", choices=("ngan", "low-e2"),
                    help="the fit's objective: low-e2 fits the Ngan optimum, then Löw's E2 from it (docs/fitting.md)")
    args = ap.parse_args(argv)
    if hasattr(brdffit, "enable_x64"):
        brdffit.enable_x64()
    from brdffit.fit import FitConfig, engine, fit_sampled, sample_materials

    if args.full_set_dtol == "off":
        engine.FULL_SET_DTOL = None  # read when the fitter is traced: before the first fit
    cfg = FitConfig()
    if args.strides:
        full, coarse = (tuple(int(x) for x in part.split("x")) for part in args.strides.split(","))
        cfg = FitConfig(full_stride=full, coarse_stride=coarse)
    cfg = replace(cfg, metric=args.metric)
    mats = _materials(args.nbrdf)
    data = [sample_materials([m], cfg) for m in mats]
    print(f"brdffit from {brdffit.__file__}; {len(mats)} materials; full-set decrement stop {args.full_set_dtol}; "
          f"strides full {cfg.full_stride}, coarse {cfg.coarse_stride}; metric {cfg.metric}")
    out = {}
    for model in args.models:
        fit_sampled([mats[0]], *data[0], model, cfg)  # compile
        ts = []
        for m, (dc, df) in zip(mats, data, strict=True):
            t0 = time.perf_counter()
            (r,) = fit_sampled([m], dc, df, model, cfg)
            ts.append(time.perf_counter() - t0)
            print(f"  {model} {m.name}: {ts[-1]:.2f} s, {r.iterations} steps, error {r.error!r}", flush=True)
            out[f"{model}/{m.name}"] = dict(t=ts[-1], err=r.error, it=int(r.iterations))
            if args.json:
                Path(args.json).write_text(json.dumps(out, indent=1))
        print(f"{model:<16} sum {sum(ts):6.2f} s   median {statistics.median(ts):.3f} s per fit", flush=True)


if __name__ == "__main__":
    main()
