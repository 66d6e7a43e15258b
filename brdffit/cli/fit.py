"""CLI verb `fit` (DESIGN.md §8)."""

from __future__ import annotations

import sys

from brdffit.batch import run_fits, summary_table
from brdffit.fit import FitConfig
from brdffit.models import fitted_models


def add_arguments(p) -> None:
    p.add_argument(
        "data",
        nargs="+",
        metavar="DATA",
        help="MERL .binary, NBRDF .h5, a directory of those, or synthetic:NAME / synthetic:all",
    )
    p.add_argument(
        "--model",
        action="append",
        required=True,
        metavar="NAME",
        help="model to fit (repeatable); 'fitted' = every DESIGN §4 model",
    )
    p.add_argument("--out", required=True, help="results.jsonl to append to")
    p.add_argument("--resume", action="store_true", help="skip (material, model) pairs already in --out")
    p.add_argument(
        "--metric",
        choices=["ngan", "low-e2"],
        default="ngan",
        help="objective to minimise (the reported `error` is always the Ngan error)",
    )
    p.add_argument(
        "--batch", type=int, default=None, help="materials per vmapped batch (default: number of JAX devices)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="fit and score on a subsampled set (stride 2 in θd, 4 in φd) instead of the standard set",
    )


def run(args) -> int:
    models = []
    for name in args.model:
        models.extend(fitted_models() if name == "fitted" else [name])
    config = FitConfig(metric=args.metric)
    if args.quick:
        config = FitConfig(metric=args.metric, full_stride=(1, 2, 4), coarse_stride=(1, 4, 8))
    written = run_fits(args.data, models, args.out, resume=args.resume, config=config, batch_size=args.batch)
    if written:
        print(summary_table(written))
    else:
        print(f"nothing to do: every (material, model) pair is already in {args.out}", file=sys.stderr)
    return 0
