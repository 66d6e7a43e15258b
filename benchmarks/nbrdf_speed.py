"""Time evaluating one NBRDF material (Sztrajman et al. 2021) on the standard measurement set (docs/metric.md).

Usage: python benchmarks/nbrdf_speed.py [MATERIAL.h5] [--repeat N]
Compilation is done first and excluded; prints the best and median of N timed evaluations.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import jax

import brdffit
from brdffit.data import SHARED_DATA_MISSING, shared_data_dir
from brdffit.data.nbrdf import nbrdf_eval, read_nbrdf
from brdffit.measure import standard_set


def main(argv=None) -> int:
    brdffit.enable_x64()  # the NBRDF evaluation is timed in float64, as the fitter uses it
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("h5", nargs="?", help="NBRDF .h5 (default: gold-metallic-paint from the shared data)")
    ap.add_argument("--repeat", type=int, default=10)
    args = ap.parse_args(argv)
    if args.h5:
        path = Path(args.h5)
    else:
        shared = shared_data_dir()
        if shared is None:
            print(f"{SHARED_DATA_MISSING}; pass an NBRDF .h5", file=sys.stderr)
            return 2
        path = shared / "merl_nbrdf" / "gold-metallic-paint.h5"
    weights = read_nbrdf(path)
    mset = standard_set()
    t0 = time.perf_counter()
    nbrdf_eval(weights, mset.wi, mset.wo).block_until_ready()
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        nbrdf_eval(weights, mset.wi, mset.wo).block_until_ready()
        times.append(time.perf_counter() - t0)
    best, med = min(times), statistics.median(times)
    dev = jax.devices()[0]
    print(
        f"nbrdf standard-set eval: {path.stem}, N = {mset.size} bins, float64, {dev.platform} "
        f"({dev.device_kind}): best {best * 1e3:.1f} ms, median {med * 1e3:.1f} ms over {args.repeat} "
        f"({mset.size / best / 1e6:.1f} M evals/s); first call incl. compile {compile_s:.2f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
