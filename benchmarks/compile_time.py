"""What compiling a model's fit program costs, per model (issue 18; benchmarks/RESULTS.md).

The engine fits a batch of materials with one jit-compiled program per (model, config, data shapes)
(`brdffit.fit.engine._batch_fitter`, docs/fitting.md, "Batching and compilation"). On a fresh machine — the
README's main job, a first `brdffit fit`, every test that fits — that program is compiled before the first fit
runs, so its compile time is part of a cold fit. Here each model's program is lowered (JAX tracing to
StableHLO) and compiled by XLA for one material, timed apart, with the program's size: StableHLO lines, and
while loops and fusions in XLA's optimized HLO. Nothing is run.
Usage:

    python benchmarks/compile_time.py [--config default|report] [MODEL ...]

`default` is `FitConfig()` (`brdffit fit`); `report` the report's per-model config (the subset polish of the
expensive models, `brdffit.report.build.model_configs`). Without models: the report's 20 default models
(`brdffit.report.build.default_models`). JAX's persistent compilation cache is not switched on here (only the
command line does that, brdffit.compile_cache).
"""

from __future__ import annotations

import argparse
import time

import brdffit


def compile_costs(name: str, config):
    """(lower s, compile s, StableHLO lines, while loops, fusions) of `name`'s batch fit program for one
    material on `config`'s sets."""
    import jax.numpy as jnp

    from brdffit.fit import engine

    mset_c, mset_f = engine.config_sets(config)
    fitter, _ = engine._batch_fitter(name, config)
    data_c = jnp.ones((1, mset_c.wi.shape[0], 3))
    data_f = jnp.ones((1, mset_f.wi.shape[0], 3))
    t0 = time.perf_counter()
    lowered = fitter.lower(data_c, data_f, mset_c, mset_f, None)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    hlo = compiled.as_text()
    return t1 - t0, t2 - t1, lowered.as_text().count("\n"), hlo.count(" while("), hlo.count("fused_computation")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", choices=("default", "report"), default="default")
    ap.add_argument("models", nargs="*")
    args = ap.parse_args(argv)
    brdffit.enable_x64()
    from brdffit.fit import FitConfig
    from brdffit.report.build import default_models, model_configs

    models = args.models or default_models()
    overrides = model_configs(models) if args.config == "report" else {}
    print(f"{'model':24s} {'lower s':>8s} {'compile s':>10s} {'total s':>8s} {'StableHLO lines':>16s} "
          f"{'while':>6s} {'fusions':>8s}")
    total = 0.0
    for name in models:
        low, comp, lines, whiles, fusions = compile_costs(name, overrides.get(name, FitConfig()))
        total += low + comp
        print(f"{name:24s} {low:8.2f} {comp:10.2f} {low + comp:8.2f} {lines:16d} {whiles:6d} {fusions:8d}",
              flush=True)
    print(f"{'sum':24s} {'':8s} {'':10s} {total:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
