"""Where a Löw E2-objective fit's seconds go (issue 14; benchmarks/RESULTS.md, "Where SGD's E2-objective fits
spend their time").

1. Per material: the Ngan fit, the E2 fit from scratch (its Ngan stage, then the E2 stage) and the E2 fit started
   from that Ngan fit (`fit_sampled(..., ngan_params=...)`, as the report makes params-e2.jsonl), with seconds,
   LM steps and E2; the last two must agree (same fit). The first material's seconds include compiling.
2. One LM step of the E2 stage on the full set, in parts: `LogProblem.normal_equations` (moments of the log
   residual's columns), the model pass it contains (`Projection.lobes_and_tangents`: value and one tangent per
   coordinate) and the Ngan stage's projected cost, each compiled once and timed as the median of 5 runs. A
   channel-separable model (SGD) is timed as the engine fits it: its channel model, whose E2 problem has one
   channel (brdffit.fit.log_residual), beside the same problem as three equal channels.

Usage (the report's config for the costly models: coarse (1, 4, 8), polish on (1, 2, 2)):

    python benchmarks/e2_profile.py --model sgd ../shared/data/merl_nbrdf/brass.h5 ../shared/data/merl_nbrdf/teflon.h5
    python benchmarks/e2_profile.py --model low-cook-torrance synthetic:chalk
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import brdffit


def _median_seconds(fn, *args, runs: int = 5) -> float:
    import jax

    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def fits(materials, model: str, config) -> None:
    from brdffit.fit import fit_sampled, sample_materials

    e2cfg = dataclasses.replace(config, metric="low-e2")
    print(f"{'material':28s} {'Ngan fit s (steps)':>20s} {'E2 fit s (steps)':>18s} {'E2 from Ngan s (steps)':>24s}  E2")
    for mat in materials:
        data_c, data_f = sample_materials([mat], config)
        rows = []
        for cfg, ngan in ((config, None), (e2cfg, None), (e2cfg, "ngan")):
            t0 = time.perf_counter()
            start = None if ngan is None else [rows[0][0].params]
            res = fit_sampled([mat], data_c, data_f, model, cfg, ngan_params=start)[0]
            rows.append((res, time.perf_counter() - t0))
        (n, tn), (a, ta), (b, tb) = rows
        same = "same" if (a.params == b.params and a.e2 == b.e2) else f"DIFFERENT ({b.e2:.6g})"
        print(f"{mat.name:28s} {tn:12.1f} ({n.iterations:4d}) {ta:10.1f} ({a.iterations:4d}) "
              f"{tb:16.1f} ({n.iterations + b.iterations:4d})  {a.e2:.6g} {same}", flush=True)


def step(material, model_name: str, config) -> None:
    import jax
    import jax.numpy as jnp

    from brdffit.fit import albedo_names, channels, config_sets, named_params, projection, start_grid
    from brdffit.fit.log_residual import LogProblem, log_target
    from brdffit.fit.varpro import target
    from brdffit.models import get_model

    _, mset = config_sets(config)
    data = jnp.asarray(material.sample(mset))
    model = get_model(model_name)
    separable = model.fit_space().separable
    if separable:  # as the engine fits it: channel 0's channel model (equal channels)
        model = channels.channel_model(model)
        data = channels.split_channels(data)[0]
    proj = projection(model)
    grid = start_grid(model.fit_space(), config)
    u = jnp.asarray(grid[len(grid) // 2])
    tg = target(mset, data)
    n_ch = 1 if separable else 3  # the engine's E2 problem: one channel for a channel model
    lp = LogProblem(proj, albedo_names(model), n_ch)
    lt = log_target(mset, data, n_ch)
    z = lp.start(u, named_params(proj, u, tg))
    parts = [
        (f"E2 step: normal equations ({n_ch} ch)", jax.jit(lambda z: lp.normal_equations(z, lt)), z),
        ("  its model pass: lobes + tangents", jax.jit(lambda u: proj.lobes_and_tangents(u, lt.wi, lt.wo)), u),
        ("Ngan stage: projected cost", jax.jit(lambda u: proj.cost(u, tg)), u),
    ]
    if separable:  # the three-channel problem of the same equal channels, for comparison
        lp3, lt3 = LogProblem(proj, albedo_names(model)), log_target(mset, data)
        z3 = lp3.start(u, named_params(proj, u, tg))
        parts.insert(1, ("E2 step: the same as 3 equal channels", jax.jit(lambda z: lp3.normal_equations(z, lt3)), z3))
    print(f"\none step on {mset.wi.shape[0]} bins ({material.name}, {model.name}, {lp.p} coordinates, "
          f"{lp.n - lp.p} albedo coordinates in E2):")
    for label, fn, x in parts:
        print(f"  {label:36s} {_median_seconds(fn, x) * 1e3:8.1f} ms", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("materials", nargs="+", help="material specs (an NBRDF .h5, a MERL .binary, synthetic:NAME)")
    ap.add_argument("--model", default="sgd")
    ap.add_argument("--no-fits", action="store_true", help="only the per-step timing")
    args = ap.parse_args()
    brdffit.enable_x64()
    from brdffit.data.sources import load_materials
    from brdffit.fit import FitConfig

    config = FitConfig(full_stride=(1, 2, 2), coarse_stride=(1, 4, 8))  # the report's, for the costly models
    materials = load_materials(args.materials)
    if not args.no_fits:
        fits(materials, args.model, config)
    step(materials[0], args.model, config)


if __name__ == "__main__":
    main()
