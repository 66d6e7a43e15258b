"""He lobe speed: the prepared lobe (`he.prepare` + `he.lobe_prepared`) against the previous `he.py`, in one run.

"Before" is `brdffit/models/he.py` as of `--before` (a git revision; default 868d4af, the last one before the
prepared lobe), loaded from git into this process; "after" is the working tree's. Both are timed in the same
process, interleaved, so that the ratio is comparable on a shared machine (the load average is printed).

* Lobe: on the full standard set (`measurement_set(1)`, ~910k bins) at a few (σ0, τ, η): the value, and the
  value with its three forward-mode tangents as the fitter forms them (`varpro.value_and_tangents`:
  `jax.linearize`, its linear map vmapped over the basis of the shape params). Before: `he_dd(σ0, τ, η, wi,
  wo)`; after: the same `he_dd` (it prepares the geometry inside every call, what the fitter gets without a
  prepared-geometry hook) and `lobe_prepared` on a geometry prepared once (what it gets with one). Median of
  `--reps` runs after a warm-up call; compilation excluded. The largest relative difference of the values
  (above he.TRUNC) is shown.
* Fits (unless `--no-fits`): `fit_sampled` with the default `FitConfig()` (polish on the full standard set) on
  NBRDF materials, once with the previous lobe (registered here as model `he-before`, with He's fit space) and
  once with the current one (`he`), interleaved per material; the first material is fitted once by each
  beforehand to compile (excluded). Time per fit and Ngan error of each.

    python benchmarks/he_speed.py [--materials a,b,...] [--before REV] [--reps 3] [--no-fits]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MATERIALS = ("blue-acrylic", "gold-metallic-paint", "alum-bronze", "orange-paint", "red-fabric")
POINTS = ((0.7, 28.0, 1.5), (2.0, 10.0, 3.0), (0.05, 28.0, 1.5), (0.2207, 28.0, 1.5), (0.01, 28.0, 1.26))


def _load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _uptime():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"load average {_load()}"


def _old_module(rev: str):
    """brdffit/models/he.py at git revision `rev`, imported as module `he_before` (it registers nothing: the
    module keeps the first registration of "he"). Its import of the registry names from `brdffit.models.base`
    (where they lived at 868d4af) is pointed at `brdffit.models`, which exports them today."""
    src = subprocess.run(
        ["git", "show", f"{rev}:brdffit/models/he.py"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    src = src.replace("from brdffit.models.base import REGISTRY, Param, linear_model, register",
                      "from brdffit.models import REGISTRY, Param, linear_model, register")
    path = Path(tempfile.mkdtemp()) / "he_before.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("he_before", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _median_time(fn, reps):
    import jax

    jax.block_until_ready(fn())
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def lobe_table(old, reps):
    import jax
    import jax.numpy as jnp

    from brdffit.fit.varpro import value_and_tangents
    from brdffit.measure import measurement_set
    from brdffit.models import he

    mset = measurement_set(1)
    wi, wo = mset.wi, mset.wo
    prep = jax.jit(he.prepare)
    t_prep = _median_time(lambda: prep(wi, wo), reps)
    geom = prep(wi, wo)

    def direct(mod):
        return lambda q, wi, wo: mod.he_dd(q[0], q[1], q[2], wi, wo)

    def prepared(q, geom):
        return he.lobe_prepared({"sigma": q[0], "tau": q[1], "eta": q[2]}, geom)

    def with_tangents(fn):  # as the fitter forms them
        return lambda q, *a: value_and_tangents(lambda p: fn(p, *a), q)

    variants = {
        "before he_dd": (direct(old), (wi, wo)),
        "after he_dd": (direct(he), (wi, wo)),
        "after lobe_prepared": (prepared, (geom,)),
    }
    value = {k: jax.jit(f) for k, (f, _) in variants.items()}
    tangents = {k: jax.jit(with_tangents(f)) for k, (f, _) in variants.items()}
    print(f"standard set: N = {mset.size} bins; he.prepare (once per set) {t_prep:.3f} s  (load {_load()})")
    print()
    print(
        "| σ0, τ, η | before value s | after value s (he_dd / prepared) | before value+3 JVP s "
        "| after value+3 JVP s (he_dd / prepared) | ratio value (prepared) | ratio value+JVP (prepared) "
        "| max rel diff | load |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    for p in POINTS:
        q = jnp.asarray(p, dtype=jnp.float64)
        tv, tj = {}, {}
        for k, (_, args) in variants.items():  # interleaved: the three variants at this point, then the next
            tv[k] = _median_time(lambda k=k, args=args, q=q: value[k](q, *args), reps)
            tj[k] = _median_time(lambda k=k, args=args, q=q: tangents[k](q, *args), reps)
        f_old = np.asarray(value["before he_dd"](q, wi, wo))
        f_new = np.asarray(value["after lobe_prepared"](q, geom))
        big = np.abs(f_old) >= he.TRUNC
        rel = float(np.max(np.abs(f_new - f_old)[big] / np.abs(f_old)[big]))
        r_v = tv["before he_dd"] / tv["after lobe_prepared"]
        r_j = tj["before he_dd"] / tj["after lobe_prepared"]
        rows.append((r_v, r_j))
        print(
            f"| {p[0]:g}, {p[1]:g}, {p[2]:g} | {tv['before he_dd']:.3f} | {tv['after he_dd']:.3f} / "
            f"{tv['after lobe_prepared']:.3f} | {tj['before he_dd']:.3f} | {tj['after he_dd']:.3f} / "
            f"{tj['after lobe_prepared']:.3f} | {r_v:.2f}× | {r_j:.2f}× | {rel:.1e} | {_load()} |",
            flush=True,
        )
    print()
    print(
        f"median ratio before/after (prepared): value {statistics.median(r[0] for r in rows):.2f}×, "
        f"value+3 JVP {statistics.median(r[1] for r in rows):.2f}×"
    )


def fit_table(old, names, nbrdf_dir: Path):
    import dataclasses

    from brdffit.data.sources import load_materials
    from brdffit.fit import FitConfig, fit_sampled, sample_materials
    from brdffit.models import REGISTRY, he, linear_model, register

    if "he-before" not in REGISTRY:  # with He's fit space: the same coordinates and start strategy as "he"
        register(
            linear_model("he-before", he.SHAPE_PARAMS, old.lobe, "He, previous lobe (benchmark only)", rgb_lobe=True,
                         space=he.SPACE)
        )
    config = FitConfig()
    materials = load_materials([str(nbrdf_dir / f"{n}.h5") for n in names])
    data_c, data_f = sample_materials(materials, config)
    print(f"fits: fit_sampled, one material per call, {config}")
    for model in ("he-before", "he"):
        t0 = time.perf_counter()
        fit_sampled(materials[:1], data_c[:1], data_f[:1], model, config)
        dt = time.perf_counter() - t0
        print(f"warm-up (compilation, excluded) {model}: {dt:.1f} s  (load {_load()})", flush=True)
    print()
    print(
        "| material | before s | after s | ratio | before Ngan E | after Ngan E | (after − before)/before "
        "| before it | after it | load |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    for i, mat in enumerate(materials):
        res = {}
        for model in ("he-before", "he"):
            t0 = time.perf_counter()
            r = fit_sampled([mat], data_c[i : i + 1], data_f[i : i + 1], model, config)[0]
            res[model] = (time.perf_counter() - t0, r)
        (tb, rb), (ta, ra) = res["he-before"], res["he"]
        rel = (ra.error - rb.error) / rb.error
        rows.append(dataclasses.asdict(ra) | {"tb": tb, "ta": ta, "rel": rel})
        print(
            f"| {mat.name} | {tb:.2f} | {ta:.2f} | {tb / ta:.2f}× | {rb.error:.8g} | {ra.error:.8g} | {rel:+.1e} "
            f"| {rb.iterations} | {ra.iterations} | {_load()} |",
            flush=True,
        )
    print()
    print(
        f"median fit s: before {statistics.median(r['tb'] for r in rows):.2f}, after "
        f"{statistics.median(r['ta'] for r in rows):.2f}; median ratio "
        f"{statistics.median(r['tb'] / r['ta'] for r in rows):.2f}×; max |relative error change| "
        f"{max(abs(r['rel']) for r in rows):.1e}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--materials", default=",".join(DEFAULT_MATERIALS), help="NBRDF names in ../shared/data/merl_nbrdf")
    ap.add_argument("--before", default="868d4af", help="git revision of the previous he.py (default 868d4af)")
    ap.add_argument("--reps", type=int, default=3, help="timed runs per lobe variant (median)")
    ap.add_argument("--no-fits", action="store_true", help="only the lobe table")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))  # this tree's brdffit (the "after"), whatever is installed

    import jax

    import brdffit  # noqa: F401  (float64)

    jax.config.update("jax_enable_x64", True)
    print("# He lobe: prepared geometry vs the previous he.py")
    print("command:", shlex.join([sys.executable, *sys.argv]))
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout
    print(
        f"tree: {head.strip()}; before: {args.before}; jax {jax.__version__} {jax.devices()}; "
        f"os.cpu_count() = {os.cpu_count()}"
    )
    print("uptime at start:", _uptime())
    print()
    old = _old_module(args.before)
    lobe_table(old, args.reps)
    if not args.no_fits:
        from brdffit.data import SHARED_DATA_MISSING, shared_data_dir

        shared = shared_data_dir()
        if shared is None:
            print(f"{SHARED_DATA_MISSING}: the fit table needs the NBRDFs; use --no-fits", file=sys.stderr)
            return 2
        print()
        fit_table(old, [n.strip() for n in args.materials.split(",") if n.strip()], shared / "merl_nbrdf")
    print()
    print("uptime at end:", _uptime())
    return 0


if __name__ == "__main__":
    sys.exit(main())
