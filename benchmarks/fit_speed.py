"""Fit speed: brdffit's fitter against `scipy.optimize.least_squares` on the same residuals, starts and data.

For each (material, model) both fit the Ngan error (docs/metric.md) on the same measurement set (the standard
set, `measurement_set(1)`, ~910k bins; `--quick`: stride (1, 2, 2)) to the same sampled data:

* brdffit: `fit_sampled` with the default `FitConfig()` (variable projection of kd, ks; box coordinates for
  the shape params; coarse grid -> LM from the best 3 grid points on the coarse subset -> LM polish on the
  full set), one material per call; its time covers everything `fit_sampled` does, including its final
  recomputation of the Ngan error through the model's eval.
* scipy ("the obvious alternative"): `least_squares(method="trf")` on the full parameter vector
  x = (kd RGB, ks RGB, shape params; an RGB shape param, as SGD's, three entries) in the model's own units, with
  the model's bounds (kd, ks >= 0, shape params in [lower, upper]), scipy's default tolerances, on the full
  set. Residuals are the ones brdffit
  projects: r = s·(f_p − f) with s = √(w cos²θi / 3W) / RMS(data) from brdffit's `varpro.target`, so
  ||r||² = E² / RMS(data)² (the docs/metric.md residual, up to one constant per material); f_p is built from
  brdffit's own `Projection.values`. The start is the one brdffit's grid picks: the best
  point of `start_grid(space, FitConfig())` by the projected cost on the coarse set, with the
  closed-form (NNLS) albedos at that point on the full set (brdffit's `named_params`). The residual and
  its Jacobian are jitted JAX functions (forward mode, `jax.jacfwd`), so scipy gets the same model code;
  what is compared is the optimisation strategy. scipy's time includes finding the start (the same grid
  search brdffit does; also shown apart).
* `--fd-material`: additionally one material with scipy's own 2-point finite-difference Jacobian (the
  plain setup: only the residual is jitted).

Compilation is excluded from every timing: each jitted function is warmed up once on the first material
(brdffit: one full `fit_sampled` call; scipy: the start, the residual and the Jacobian); the warm-up times
are printed separately. Both sides use every core XLA uses. Wall and CPU (process) times are both shown;
on a shared machine the load average is printed at the start and the end.

    python benchmarks/fit_speed.py [--materials a,b,...] [--models ggx,cook-torrance] [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import statistics
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_MATERIALS = ("blue-acrylic", "gold-metallic-paint", "white-diffuse-bball", "alum-bronze", "red-fabric")
DEFAULT_MODELS = ("ggx", "cook-torrance")
QUICK_STRIDE = (1, 2, 2)


def _load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _git_state() -> str:
    """The commit of the working tree and whether the fitter's sources differ from it."""
    import subprocess

    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "brdffit"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    changed = [line[3:] for line in dirty if line.strip()]
    return f"commit {head}" + (f", uncommitted changes in: {', '.join(changed)}" if changed else ", brdffit/ clean")


class Clock:
    """Wall and process-CPU seconds of a block."""

    def __enter__(self):
        self.w0, self.c0 = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.w0
        self.cpu = time.process_time() - self.c0


class ScipyFit:
    """`least_squares(trf)` on (kd, ks, shape) of one model, with brdffit's residuals and grid start."""

    def __init__(self, model_name, config):
        import jax
        import jax.numpy as jnp

        from brdffit.fit import albedo_names, fit_space, named_params, projection, start_grid
        from brdffit.fit.space import coordinate_names
        from brdffit.fit.varpro import target
        from brdffit.models import get_model

        self.model = model = get_model(model_name)
        space = fit_space(model)
        shape_names = tuple(p.name for p in model.shape_params)
        if tuple(p.name for p in space.params) != shape_names:
            raise SystemExit(f"{model_name}: the fitter uses a reparametrised space; not supported here")
        self.names = albedo_names(model)
        k = len(self.names)
        self.k = k
        self.shape_names = shape_names
        # an RGB shape param (SGD's per-channel shapes) is three entries of x, one per channel
        self.sizes = sizes = [3 if p.rgb else 1 for p in model.shape_params]
        self.offsets = offsets = [3 * k + sum(sizes[:i]) for i in range(len(sizes))]
        per_entry = [p for p, n in zip(model.shape_params, sizes, strict=True) for _ in range(n)]
        self.lower = np.array([0.0] * (3 * k) + [p.lower for p in per_entry])
        self.upper = np.array([np.inf] * (3 * k) + [p.upper for p in per_entry])
        self.labels = coordinate_names(space)  # 'alpha', or 'alpha[r]' ... per entry of an RGB shape param
        grid = jnp.asarray(start_grid(space, config))
        proj = projection(model)

        def start(data_c, data_f, mset_c, mset_f):
            tg_c, tg_f = target(mset_c, data_c), target(mset_f, data_f)
            costs = jax.lax.map(lambda u: proj.cost(u, tg_c), grid)
            costs = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
            u0 = grid[jnp.argmin(costs)]
            p = named_params(proj, u0, tg_f)  # shape params at u0 and the closed-form albedos on the full set
            x0 = jnp.concatenate([p[n] for n in self.names] + [jnp.reshape(p[n], (-1,)) for n in shape_names])
            return x0, tg_f, proj.cost(u0, tg_f)

        def residual(x, tg):
            albedo = jnp.reshape(x[: 3 * k], (k, 3))  # (K, 3): kd, then one per lobe
            shape = {n: x[o : o + z] if z == 3 else x[o] for n, o, z in zip(shape_names, offsets, sizes, strict=True)}
            f = proj.values(shape, albedo, tg.wi, tg.wo)
            return (jnp.sqrt(tg.s2)[:, None] * (f - tg.data.T)).ravel()

        self.start = jax.jit(start)
        self.residual = jax.jit(residual)
        self.jacobian = jax.jit(jax.jacfwd(residual))

    def fit(self, x0, args, jac="jax", tr_solver="exact"):
        import jax.numpy as jnp
        from scipy.optimize import least_squares

        def fun(x):
            return np.asarray(self.residual(jnp.asarray(x), args))

        def jacobian(x):
            return np.asarray(self.jacobian(jnp.asarray(x), args))

        return least_squares(
            fun,
            np.asarray(x0),
            jac=jacobian if jac == "jax" else "2-point",
            bounds=(self.lower, self.upper),
            method="trf",
            tr_solver=tr_solver,
        )

    def named(self, x):
        out = {}
        for i, n in enumerate(self.names):
            out[n] = [float(v) for v in x[3 * i : 3 * i + 3]]
        for n, o, z in zip(self.shape_names, self.offsets, self.sizes, strict=True):
            out[n] = [float(v) for v in x[o : o + z]] if z == 3 else float(x[o])
        return out

    def error(self, named, data_f, mset_f):
        """The Ngan error as `fit_arrays` recomputes brdffit's (jitted model eval, `metrics.ngan_error`)."""
        import jax
        import jax.numpy as jnp

        from brdffit import metrics

        if not hasattr(self, "_eval"):
            self._eval = jax.jit(self.model.eval)
        f = self._eval(self.model.params_from(named), mset_f.wi, mset_f.wo)
        return float(metrics.ngan_error(f, jnp.asarray(data_f), mset_f))

    def at_bound(self, x):
        lo, hi = self.lower[3 * self.k :], self.upper[3 * self.k :]
        xs = x[3 * self.k :]
        span = hi - lo
        return [
            n
            for n, v, a, b, w in zip(self.labels, xs, lo, hi, span, strict=True)
            if v - a < 1e-6 * w or b - v < 1e-6 * w
        ]


def _bound_str(names) -> str:
    return " at bound: " + ",".join(names) if names else ""


def _fmt_params(p: dict) -> str:
    parts = []
    for k, v in p.items():
        if isinstance(v, list):
            parts.append(f"{k}=[" + ",".join(f"{x:.4g}" for x in v) + "]")
        else:
            parts.append(f"{k}={v:.4g}")
    return " ".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--materials",
        default=",".join(DEFAULT_MATERIALS),
        help="comma-separated NBRDF material names in ../shared/data/merl_nbrdf (or .h5 paths)",
    )
    ap.add_argument("--models", default=",".join(DEFAULT_MODELS), help="comma-separated fitted model names")
    ap.add_argument(
        "--quick", action="store_true", help=f"smoke run: full set at stride {QUICK_STRIDE}, first 2 materials"
    )
    ap.add_argument(
        "--fd-material",
        default=None,
        help="also run scipy with its 2-point finite-difference Jacobian on this material "
        "(default: the first material; 'none' to skip)",
    )
    ap.add_argument(
        "--tr-solver",
        choices=("exact", "lsmr"),
        default="exact",
        help="scipy's trust-region subproblem solver (default 'exact', scipy's default for a dense Jacobian)",
    )
    ap.add_argument("--verbose", action="store_true", help="print the fitted params of both")
    args = ap.parse_args(argv)

    import jax

    import brdffit

    brdffit.enable_x64()  # the fitter and the metric run in float64
    from brdffit.data import SHARED_DATA_MISSING, shared_data_dir
    from brdffit.data.sources import load_materials
    from brdffit.fit import FitConfig, fit_sampled, sample_materials
    from brdffit.measure import measurement_set

    names = [m.strip() for m in args.materials.split(",") if m.strip()]
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    config = FitConfig()
    if args.quick:
        names = names[:2]
        config = FitConfig(full_stride=QUICK_STRIDE)
    fd_name = names[0] if args.fd_material is None else args.fd_material
    if fd_name.lower() == "none":
        fd_name = None

    print("# brdffit fit speed vs scipy.optimize.least_squares(trf)")
    print("command:", shlex.join([sys.executable, *sys.argv]))
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"os.cpu_count() = {os.cpu_count()}, python {platform.python_version()}"
    )
    import scipy

    print(f"brdffit tree: {_git_state()}")
    print(f"jax {jax.__version__} devices: {jax.devices()}, scipy {scipy.__version__}")
    print(
        f"load average at start (1, 5, 15 min): {_load()}"
        + ("  <- the machine is busy: timings taken under load" if os.getloadavg()[0] > 0.5 else "")
    )

    shared = shared_data_dir()
    if shared is None and not all(n.endswith(".h5") for n in names):
        print(f"{SHARED_DATA_MISSING}: pass the materials as .h5 paths", file=sys.stderr)
        return 2
    paths = [Path(n) if n.endswith(".h5") else shared / "merl_nbrdf" / f"{n}.h5" for n in names]
    materials = load_materials([str(p) for p in paths])
    mset_c, mset_f = measurement_set(config.coarse_stride), measurement_set(config.full_stride)
    with Clock() as c:
        data_c, data_f = sample_materials(materials, config)
    print(f"materials: {', '.join(m.name for m in materials)} (NBRDF, sampled once in {c.wall:.1f} s)")
    print(
        f"full set: stride {config.full_stride}, N = {mset_f.size} bins ({3 * mset_f.size} residuals); "
        f"coarse set: stride {config.coarse_stride}, N = {mset_c.size}"
    )
    print(f"brdffit: fit_sampled, one material per call, {config}")
    print(
        f"scipy: least_squares(method='trf', tr_solver='{args.tr_solver}', bounds, default tolerances), "
        "x = (kd, ks, shape), jitted JAX "
        "residual + jax.jacfwd Jacobian; start = brdffit's best grid point (+ NNLS albedos); time = start + solve"
    )
    print("compilation excluded: every jitted function warmed up once on the first material (times below)")
    print()

    rows = []
    fd_rows = []
    for model_name in models:
        sp = ScipyFit(model_name, config)
        # ---- warm-up (compilation) on the first material
        with Clock() as cb:
            fit_sampled(materials[:1], data_c[:1], data_f[:1], model_name, config)
        with Clock() as cs:
            x0, fargs, _ = jax.block_until_ready(sp.start(data_c[0], data_f[0], mset_c, mset_f))
            jax.block_until_ready(sp.residual(x0, fargs))
            jax.block_until_ready(sp.jacobian(x0, fargs))
        print(
            f"[{model_name}] warm-up incl. compilation (excluded from the table): brdffit first "
            f"fit_sampled {cb.wall:.1f} s; scipy side start + residual + Jacobian {cs.wall:.1f} s  "
            f"(load {_load()})",
            flush=True,
        )
        for i, mat in enumerate(materials):
            with Clock() as cb:
                res = fit_sampled([mat], data_c[i : i + 1], data_f[i : i + 1], model_name, config)[0]
            with Clock() as c0:
                x0, fargs, cost0 = jax.block_until_ready(sp.start(data_c[i], data_f[i], mset_c, mset_f))
            with Clock() as c1:
                sol = sp.fit(x0, fargs, tr_solver=args.tr_solver)
            named = sp.named(sol.x)
            with Clock() as ce:
                e_s = sp.error(named, data_f[i], mset_f)
            row = dict(
                material=mat.name,
                model=model_name,
                b_wall=cb.wall,
                b_cpu=cb.cpu,
                b_err=res.error,
                b_iter=res.iterations,
                b_conv=res.converged,
                b_bound=res.at_bound,
                s_start=c0.wall,
                s_solve=c1.wall,
                s_wall=c0.wall + c1.wall,
                s_cpu=c0.cpu + c1.cpu,
                s_err=e_s,
                s_nfev=sol.nfev,
                s_njev=sol.njev,
                s_status=sol.status,
                s_bound=sp.at_bound(sol.x),
                err_eval=ce.wall,
                start_err=sp.error(sp.named(np.asarray(x0)), data_f[i], mset_f),
            )
            rows.append(row)
            print(
                f"  {mat.name:22s} brdffit {cb.wall:7.2f} s  E={res.error:.6g}  it={res.iterations}"
                f"{' conv' if res.converged else ' NOT-conv'}{_bound_str(res.at_bound)}"
                f" | scipy {row['s_wall']:7.2f} s (start {c0.wall:.2f} + solve {c1.wall:.2f})  E={e_s:.6g}"
                f"  nfev={sol.nfev} njev={sol.njev} status={sol.status}"
                f"{_bound_str(row['s_bound'])}  (load {_load()})",
                flush=True,
            )
            if args.verbose:
                print(f"      brdffit: {_fmt_params(res.params)}")
                print(f"      scipy:   {_fmt_params(named)}")
            if fd_name is not None and mat.name == fd_name:
                with Clock() as cf:
                    sol_fd = sp.fit(x0, fargs, jac="2-point", tr_solver=args.tr_solver)
                e_fd = sp.error(sp.named(sol_fd.x), data_f[i], mset_f)
                fd_rows.append(
                    dict(
                        material=mat.name,
                        model=model_name,
                        wall=c0.wall + cf.wall,
                        cpu=c0.cpu + cf.cpu,
                        err=e_fd,
                        nfev=sol_fd.nfev,
                        njev=sol_fd.njev,
                        status=sol_fd.status,
                        b_wall=cb.wall,
                        b_err=res.error,
                    )
                )
                print(
                    f"  {mat.name:22s} scipy 2-point FD Jacobian: {c0.wall + cf.wall:7.2f} s  E={e_fd:.6g}"
                    f"  nfev={sol_fd.nfev} njev={sol_fd.njev} status={sol_fd.status}  (load {_load()})",
                    flush=True,
                )
        print(flush=True)

    # ---- the table
    print("## Results (wall seconds per (material, model), compilation excluded)")
    print()
    print(
        "| material | model | brdffit s | scipy s | ratio scipy/brdffit | CPU-time ratio | brdffit Ngan E "
        "| scipy Ngan E | brdffit E ≤ scipy E |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|:---:|")
    tol = 1e-9
    for r in rows:
        ok = r["b_err"] <= r["s_err"] * (1 + tol)
        print(
            f"| {r['material']} | {r['model']} | {r['b_wall']:.2f} | {r['s_wall']:.2f} "
            f"| {r['s_wall'] / r['b_wall']:.1f}× | {r['s_cpu'] / r['b_cpu']:.1f}× | {r['b_err']:.6g} "
            f"| {r['s_err']:.6g} | {'yes' if ok else 'NO'} |"
        )
    print()
    ratios = [r["s_wall"] / r["b_wall"] for r in rows]
    cpu_ratios = [r["s_cpu"] / r["b_cpu"] for r in rows]
    print(
        f"median ratio scipy/brdffit (wall): {statistics.median(ratios):.1f}×  "
        f"(min {min(ratios):.1f}×, max {max(ratios):.1f}×); CPU-time: {statistics.median(cpu_ratios):.1f}×"
    )
    print(
        f"median brdffit seconds per (material, model): {statistics.median(r['b_wall'] for r in rows):.2f} s; "
        f"median scipy: {statistics.median(r['s_wall'] for r in rows):.2f} s "
        f"(of which start {statistics.median(r['s_start'] for r in rows):.2f} s)"
    )
    print(
        f"(brdffit's time includes its final Ngan-error recomputation (model eval + metrics.ngan_error); the "
        f"same computation for scipy's params, not in scipy's time, took a median "
        f"{statistics.median(r['err_eval'] for r in rows):.2f} s)"
    )
    n_ok = sum(r["b_err"] <= r["s_err"] * (1 + tol) for r in rows)
    print(f"brdffit error ≤ scipy error (rel. tol {tol:g}): {n_ok} of {len(rows)}")
    for r in rows:
        rel = (r["b_err"] - r["s_err"]) / r["s_err"]
        print(
            f"  {r['material']:22s} {r['model']:14s} (E_brdffit − E_scipy)/E_scipy = {rel:+.2e}  "
            f"(E at the shared grid start = {r['start_err']:.6g})"
        )
    if fd_rows:
        print()
        print("## scipy with its own 2-point finite-difference Jacobian (residual jitted; same start)")
        print()
        print(
            "| material | model | scipy-FD s | ratio scipy-FD/brdffit | scipy-FD Ngan E | brdffit Ngan E "
            "| nfev | njev |"
        )
        print("|---|---|---:|---:|---:|---:|---:|---:|")
        for r in fd_rows:
            print(
                f"| {r['material']} | {r['model']} | {r['wall']:.2f} | {r['wall'] / r['b_wall']:.1f}× "
                f"| {r['err']:.6g} | {r['b_err']:.6g} | {r['nfev']} | {r['njev']} |"
            )
    print()
    print(f"load average at end (1, 5, 15 min): {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
