"""What one LM step's pass over the bins costs, per model, against GGX's (issue 18; benchmarks/RESULTS.md).

`Model.eval_cost` (the lobe's cost per bin relative to GGX) times (coordinates + 1) is a model's step work
(`brdffit.fit.space.step_work`), which decides the report's subset polish (`brdffit.report.build.EXPENSIVE_WORK`)
and the recovery tests' sets. This measures what it estimates: the fitter's moments (`Projection.moments`) on
the standard set at one point of the box (every coordinate 0.4), the value alone and with the coordinates'
tangents, each jitted and timed after a compile (best of `--reps`), with each ratio to GGX's. The data are
random (the moments' cost does not depend on them). Usage:

    python benchmarks/step_cost.py [--reps 5] [MODEL ...]

Without models: ggx, he, epd, student-t, cook-torrance, ward. The implied eval_cost is the tangent pass's ratio
to GGX's scaled by (GGX's coordinates + 1)/(the model's + 1).
"""

from __future__ import annotations

import argparse
import platform
import time


def pass_seconds(name: str, tg, reps: int) -> tuple[float, float, int]:
    """(value pass s, value + tangents pass s, coordinates) of `name`'s moments on target `tg`."""
    import jax
    import jax.numpy as jnp

    from brdffit.fit import engine
    from brdffit.fit import space as fs
    from brdffit.models import get_model

    model = get_model(name)
    proj = engine.projection(model)
    p = fs.n_coordinates(fs.fit_space(model))
    out = []
    for derivs in (False, True):
        f = jax.jit(lambda u, tg, d=derivs: proj.moments(u, tg, d))
        jax.block_until_ready(f(jnp.full((p,), 0.4), tg))
        ts = []
        for k in range(reps):
            u = jnp.full((p,), 0.4 + 0.01 * k)
            t0 = time.perf_counter()
            jax.block_until_ready(f(u, tg))
            ts.append(time.perf_counter() - t0)
        out.append(min(ts))
    return out[0], out[1], p


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=["ggx", "he", "epd", "student-t", "cook-torrance", "ward"])
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)
    import brdffit

    brdffit.enable_x64()
    import jax.numpy as jnp
    import numpy as np

    from brdffit.fit.space import step_work
    from brdffit.fit.varpro import target
    from brdffit.measure import measurement_set
    from brdffit.models import get_model

    mset = measurement_set((1, 1, 1))
    data = jnp.asarray(np.abs(np.random.default_rng(0).normal(0.1, 0.05, (mset.size, 3))))
    tg = target(mset, data)
    print(f"{platform.processor() or platform.machine()}; standard set, {mset.size} bins; best of {args.reps}")
    v_ggx, t_ggx, p_ggx = pass_seconds("ggx", tg, args.reps)
    print(f"{'model':<16} {'coords':>6} {'eval_cost':>9} {'step_work':>9} {'value s':>8} {'x ggx':>6} "
          f"{'tangents s':>10} {'x ggx':>6} {'implied eval_cost':>17}")
    for name in args.models:
        v, t, p = (v_ggx, t_ggx, p_ggx) if name == "ggx" else pass_seconds(name, tg, args.reps)
        model = get_model(name)
        implied = t / t_ggx * (p_ggx + 1) / (p + 1)
        print(f"{name:<16} {p:>6} {model.eval_cost:>9.1f} {step_work(model):>9.1f} {v:>8.4f} {v / v_ggx:>6.2f} "
              f"{t:>10.4f} {t / t_ggx:>6.2f} {implied:>17.2f}", flush=True)


if __name__ == "__main__":
    main()
