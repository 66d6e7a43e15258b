"""Per-fit seconds of the fitter alone, for A/B comparisons of two checkouts on one machine state.

Samples each material of the embedded synthetic bank once, compiles each model's fit, then times
`brdffit.fit.fit_sampled` per material and prints the sum and the median. Runs against whichever brdffit is on
the path, old commits included (`enable_x64` is called only where it exists), so that

    PYTHONPATH=/path/to/old/checkout python benchmarks/fit_per_material.py
    PYTHONPATH=. python benchmarks/fit_per_material.py

run back to back compare the code, not the machine (benchmarks/RESULTS.md, "The README main job").
"""

from __future__ import annotations

import argparse
import statistics
import time

import brdffit


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=["ward", "ggx", "cook-torrance", "ggx2"])
    args = ap.parse_args(argv)
    if hasattr(brdffit, "enable_x64"):
        brdffit.enable_x64()
    from brdffit.data.sources import load_materials
    from brdffit.fit import fit_sampled, sample_materials

    mats = load_materials(["synthetic:all"])
    data = [sample_materials([m]) for m in mats]
    print(f"brdffit from {brdffit.__file__}; {len(mats)} materials")
    for model in args.models:
        fit_sampled([mats[0]], *data[0], model)  # compile
        ts = []
        for m, (dc, df) in zip(mats, data, strict=True):
            t0 = time.perf_counter()
            fit_sampled([m], dc, df, model)
            ts.append(time.perf_counter() - t0)
        print(f"{model:<16} sum {sum(ts):6.2f} s   median {statistics.median(ts):.3f} s per fit", flush=True)


if __name__ == "__main__":
    main()
