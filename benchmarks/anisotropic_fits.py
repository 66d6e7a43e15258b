"""Anisotropic against isotropic models on the anisotropic synthetic targets, all on the 4-D standard set.

For each target of `synthetic:anisotropic` (docs/formats.md, "Anisotropic targets") every model is fitted with
`brdffit fit`'s own path (`brdffit.batch.run_fits`: a pair with an anisotropic material or model is fitted and
scored on the 4-D sets, `brdffit.measure_aniso`), and the table gives per target the best anisotropic and the
best isotropic model, their Ngan errors and the ratio best isotropic / best anisotropic. With `--isotropic`
(default: synthetic:gold and synthetic:two-lobe-plastic) each anisotropic model's isotropic sibling
(`Model.counterparts`) is fitted to those isotropic targets on the same 4-D sets, and the two errors are
compared: on isotropic data the anisotropic sibling should come out isotropic (αx = αy) with the same error.

Fits are appended to `--out` (resumed, so an interruption loses nothing).

    python benchmarks/anisotropic_fits.py [--out /tmp/anisotropic_fits.jsonl] [--quick]
"""

from __future__ import annotations

import argparse
import io
import sys
import time

ISO_MODELS = ("lambert", "ward", "ward-duer", "blinn-phong", "lafortune", "ashikhmin-shirley", "cook-torrance", "ggx",
              "beckmann", "student-t")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/anisotropic_fits.jsonl", help="results file (appended, resumed)")
    ap.add_argument("--isotropic", default="synthetic:gold,synthetic:two-lobe-plastic",
                    help="comma-separated isotropic targets for the sibling check ('' to skip)")
    ap.add_argument("--quick", action="store_true", help="the coarse 4-D set as the full set (`brdffit fit --quick`)")
    args = ap.parse_args(argv)

    import brdffit

    brdffit.enable_x64()
    from dataclasses import replace

    from brdffit.batch import run_fits
    from brdffit.cli.fit import QUICK
    from brdffit.data import synthetic
    from brdffit.fit import FitConfig
    from brdffit.models import REGISTRY
    from brdffit.results import read_results

    config = replace(FitConfig(), **QUICK) if args.quick else FitConfig()
    aniso = [n for n, m in REGISTRY.items() if m.anisotropic]
    t0 = time.perf_counter()
    run_fits(["synthetic:anisotropic"], list(ISO_MODELS) + aniso, args.out, resume=True, config=config)
    iso_specs = [s for s in args.isotropic.split(",") if s]
    siblings = {n: dict(REGISTRY[n].counterparts)["isotropic"] for n in aniso}
    if iso_specs:
        run_fits(iso_specs, aniso + sorted(set(siblings.values())), args.out, resume=True,
                 config=replace(config, anisotropic=True), stream=io.StringIO())
    wall = time.perf_counter() - t0
    recs = {(r["material"], r["model"]): r for r in read_results(args.out)}

    print(f"\n{'target':<24} {'best anisotropic':<26} {'best isotropic':<26} {'iso/aniso':>9}")
    for name in synthetic.anisotropic_names():
        def best(models, name=name):
            got = [(recs[name, m]["error"], m) for m in models if (name, m) in recs]
            return min(got)

        ea, ma = best(aniso)
        ei, mi = best(ISO_MODELS)
        print(f"{name:<24} {ma + f' {ea:.4g}':<26} {mi + f' {ei:.4g}':<26} {ei / ea:>8.2f}×")
    if iso_specs:
        print(f"\n{'isotropic target':<20} {'anisotropic model':<24} {'error':>10} {'sibling error':>14} "
              f"{'rel. diff':>10} {'αx/αy':>7}")
        for spec in iso_specs:
            mat = spec.split(":", 1)[1]
            for a in aniso:
                ra, ri = recs.get((mat, a)), recs.get((mat, siblings[a]))
                if ra is None or ri is None:
                    continue
                p = ra["params"]
                ax, ay = (p["alpha_x"], p["alpha_y"]) if "alpha_x" in p else (p["nu"], p["nv"])
                print(f"{mat:<20} {a:<24} {ra['error']:>10.5g} {ri['error']:>14.5g} "
                      f"{(ra['error'] - ri['error']) / ri['error']:>+10.2e} {ax / ay:>7.4f}")
    print(f"\nwall {wall:.0f} s (fits not already in {args.out}); command: python benchmarks/anisotropic_fits.py "
          + " ".join(argv if argv is not None else sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
