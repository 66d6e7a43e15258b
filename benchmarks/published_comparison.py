"""Our fits vs the published Ngan et al. 2005 parameters, on the same data under the same metric (docs/metric.md).

For each material of the NBRDF stand-in for MERL and each Ngan model, fits the model with brdffit and
evaluates the published parameters on the same standard set; prints both errors, their ratio and the counts
ours ≤ published. With --results it scores an existing results.jsonl instead of fitting.

    python benchmarks/published_comparison.py [--materials a,b,...] [--models ward,...] [--results FILE]
"""

from __future__ import annotations

import argparse
import json
import sys

import jax
import numpy as np

import brdffit
from brdffit import metrics
from brdffit.data import SHARED_DATA_MISSING, shared_data_dir
from brdffit.data.published import load_published
from brdffit.data.sources import load_materials
from brdffit.fit import FitConfig, fit_sampled, sample_materials
from brdffit.measure import measurement_set
from brdffit.models import get_model
from brdffit.results import read_results

NGAN = ["ward", "ward-duer", "blinn-phong", "lafortune", "cook-torrance", "ashikhmin-shirley", "he"]


def published_error(model_name, params, data, mset):
    model = get_model(model_name)
    f = jax.jit(model.eval)(model.params_from(params), mset.wi, mset.wo)
    return float(metrics.ngan_error(f, data, mset))


def main(argv=None):
    brdffit.enable_x64()  # fits and metrics in float64
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--materials", default=None, help="comma-separated names (default: all with a published fit)")
    ap.add_argument("--models", default=",".join(NGAN))
    ap.add_argument("--results", default=None, help="score this results.jsonl instead of fitting")
    ap.add_argument("--out", default=None, help="write rows as JSON lines here")
    args = ap.parse_args(argv)
    shared = shared_data_dir()
    if shared is None:
        print(SHARED_DATA_MISSING, file=sys.stderr)
        return 2
    published = load_published(shared / "published_fits")
    models = args.models.split(",")
    names = sorted({m for (m, _) in published})
    if args.materials:
        names = args.materials.split(",")
    ours = {}
    if args.results:
        ours = {(r["material"], r["model"]): r for r in read_results(args.results)}
    mset = measurement_set(1)
    rows = []
    for name in names:
        mat = load_materials(str(shared / "merl_nbrdf" / f"{name}.h5"))[0]
        data_c, data_f = sample_materials([mat], FitConfig())
        for model in models:
            if (name, model) not in published:
                continue
            pub = published_error(model, published[(name, model)], data_f[0], mset)
            if args.results:
                rec = ours.get((name, model))
                if rec is None:
                    continue
                err, secs = rec["error"], rec["seconds"]
            else:
                res = fit_sampled([mat], data_c, data_f, model)[0]
                err, secs = res.error, res.seconds
            row = {"material": name, "model": model, "ours": err, "published": pub, "ratio": err / pub,
                   "seconds": secs}
            rows.append(row)
            print(f"{name:<28} {model:<18} ours {err:.5g}  published {pub:.5g}  ratio {err / pub:.4f}  {secs:.1f}s",
                  flush=True)
            if args.out:
                with open(args.out, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
    print()
    for model in models:
        rs = [r for r in rows if r["model"] == model]
        if rs:
            le = sum(r["ours"] <= r["published"] for r in rs)
            le_slack = sum(r["ours"] <= 1.001 * r["published"] for r in rs)
            print(f"{model:<18} ours ≤ published: {le}/{len(rs)}  (≤ 1.001×: {le_slack}/{len(rs)})  "
                  f"median ratio {np.median([r['ratio'] for r in rs]):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
