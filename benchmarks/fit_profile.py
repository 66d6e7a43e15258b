"""Where a fit's seconds go, per model and stage (issue 18's profile table, benchmarks/RESULTS.md).

The engine's batch fit (`brdffit.fit.engine`) is one compiled program; here its stages are compiled and timed
separately, from the same pieces, on materials of the embedded synthetic bank:

1. grid  — the projected cost at every start of the model's grid (on every `grid_bins`-th coarse bin);
2. coarse — LM from the best `n_starts` grid points (local minima first) on the coarse set;
3. polish — LM from the best coarse result on the full set (seeded with its secant term);
4. score — Ngan error and Löw E2 of the final params through the model's own eval on the full set.

Each stage is run once to compile and once timed; the table prints per model the median seconds of each
stage, the median LM steps (coarse: summed over the starts), and the compile seconds of the first material.
The stage sum is close to, not equal to, `fit_sampled`'s time (one program fuses across stages). A
channel-separable model (SGD) is profiled as the engine fits it: its one-channel model, once per channel, the
three summed per material. Usage:

    python benchmarks/fit_profile.py [--materials N] [--full-stride 1,1,1] [--coarse-stride 1,3,6] [MODEL ...]
"""

from __future__ import annotations

import argparse
import statistics
import time

import brdffit


def _timed(fn, *args):
    import jax

    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return out, time.perf_counter() - t0


def profile_model(name: str, data, config):
    """Per-material stage seconds and steps of fitting `name` to `data` [(data_c, data_f), ...]."""
    import jax
    import jax.numpy as jnp

    from brdffit import metrics
    from brdffit.fit import engine
    from brdffit.fit import space as fs
    from brdffit.fit.channels import channel_model, split_channels
    from brdffit.fit.varpro import every_kth_bin, target
    from brdffit.measure import measurement_set
    from brdffit.models import get_model
    from brdffit.terms.ndf_after_ngan import coarse_tables

    model = get_model(name)
    separable = fs.fit_space(model).separable
    if separable:  # as the engine fits it: the one-channel model, once per channel (brdffit.fit.channels)
        model = channel_model(model)
    proj = engine.projection(model)
    space = fs.fit_space(model)
    grid = jnp.asarray(engine.start_grid(space, config))
    n_starts = min(space.n_starts if config.n_starts is None else config.n_starts, grid.shape[0])
    mc, mf = measurement_set(config.coarse_stride), measurement_set(config.full_stride)

    @jax.jit
    def grid_stage(dc):
        tg = every_kth_bin(target(mc, dc), space.grid_bins)
        with coarse_tables(engine.GRID_TABLE_DIVISOR):  # as the engine (a no-op but for a tabulated Λ)
            costs = jax.lax.map(lambda u: proj.cost(u, tg), grid)
        costs = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
        return grid[fs.start_order(costs, fs.grid_dims(space))[:n_starts]]

    @jax.jit
    def coarse_stage(dc, starts):
        tg = target(mc, dc)
        with coarse_tables(engine.COARSE_TABLE_DIVISOR):
            us, cs, steps, _, ss = jax.lax.map(lambda u0: engine._coarse_run(proj, u0, tg, config), starts)
        best = jnp.argmin(jnp.where(jnp.isfinite(cs), cs, jnp.inf))
        return us[best], ss[best], jnp.sum(steps)

    @jax.jit
    def polish_stage(df, u, s):
        u2, _, n2, _, _ = engine._solve(proj, u, target(mf, df), config, s_init=s, dtol=engine.FULL_SET_DTOL)
        return u2, n2

    @jax.jit
    def score_stage(df, u):
        params = engine.named_params(proj, u, target(mf, df))
        values = model.eval(model.params_from(params), mf.wi, mf.wo)
        return metrics.ngan_error(values, df, mf), metrics.low_e2(values, df, mf)

    def run(dc, df):
        starts, t_grid = _timed(grid_stage, dc)
        (u, s, n_c), t_coarse = _timed(coarse_stage, dc, starts)
        (u2, n_p), t_polish = _timed(polish_stage, df, u, s)
        (err, _), t_score = _timed(score_stage, df, u2)
        return dict(grid=t_grid, coarse=t_coarse, polish=t_polish, score=t_score,
                    coarse_steps=int(n_c), polish_steps=int(n_p), error=float(err))

    def run_material(dc, df):
        if not separable:
            return run(dc, df)
        per = [run(c, f) for c, f in zip(split_channels(dc), split_channels(df), strict=True)]
        return {k: sum(r[k] for r in per) for k in per[0]}  # the three channel fits (error: their sum, unused)

    data = [(jnp.asarray(dc), jnp.asarray(df)) for dc, df in data]
    first = run_material(*data[0])  # compiles every stage
    rows = [run_material(dc, df) for dc, df in data]
    stages = ("grid", "coarse", "polish", "score")
    compile_s = sum(first[k] for k in stages) - sum(rows[0][k] for k in stages)
    return rows, compile_s


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=["ward", "ggx", "cook-torrance", "ggx2", "he"])
    ap.add_argument("--materials", type=int, default=5, help="the first N materials of the synthetic bank")
    ap.add_argument("--full-stride", default="1,1,1", help="the full set's (θh, θd, φd) stride")
    ap.add_argument("--coarse-stride", default="1,3,6", help="the coarse set's (θh, θd, φd) stride")
    args = ap.parse_args(argv)
    brdffit.enable_x64()
    from brdffit.data.sources import load_materials
    from brdffit.fit import FitConfig, sample_materials

    strides = [tuple(int(x) for x in a.split(",")) for a in (args.full_stride, args.coarse_stride)]
    config = FitConfig(full_stride=strides[0], coarse_stride=strides[1])
    mats = load_materials(["synthetic:all"])[: args.materials]
    data = [tuple(a[0] for a in sample_materials([m], config)) for m in mats]
    print(f"{len(mats)} synthetic materials, coarse stride {config.coarse_stride}, full stride {config.full_stride}")
    head = (f"{'model':<16} {'grid s':>7} {'coarse s':>8} {'steps':>6} {'polish s':>8} {'steps':>6} "
            f"{'score s':>7} {'sum s':>6} {'compile s':>9}")
    print(head)
    print("-" * len(head))
    for name in args.models:
        rows, compile_s = profile_model(name, data, config)
        med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
        total = med["grid"] + med["coarse"] + med["polish"] + med["score"]
        print(f"{name:<16} {med['grid']:7.3f} {med['coarse']:8.3f} {med['coarse_steps']:6.0f} {med['polish']:8.3f} "
              f"{med['polish_steps']:6.0f} {med['score']:7.3f} {total:6.2f} {compile_s:9.1f}", flush=True)


if __name__ == "__main__":
    main()
