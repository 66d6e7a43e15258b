"""CLI verb `fit` (docs/cli.md): fit models to materials, appending one results.jsonl line per fit."""

from __future__ import annotations

import sys

from brdffit.batch import run_fits, summary_table
from brdffit.fit import FitConfig
from brdffit.models import fitted_models

# --quick: the subsampled sets (isotropic strides; for the 4-D sets the coarse resolution as the full set)
QUICK = {"full_stride": (1, 2, 4), "coarse_stride": (1, 4, 8), "full_resolution": "coarse",
         "coarse_resolution": (12, 8, 12, 24)}


def add_arguments(p) -> None:
    p.add_argument(
        "data",
        nargs="+",
        metavar="DATA",
        help="MERL .binary, NBRDF .h5, a directory of those, or synthetic:NAME / synthetic:all (docs/formats.md); "
        "a bad input is skipped with its reason (exit status 3), the others are fitted",
    )
    p.add_argument(
        "--model",
        action="append",
        required=True,
        metavar="NAME",
        help="model to fit, repeatable (--model ward --model ggx); 'fitted' = every model of the fitted set "
        "(docs/models.md; 'brdffit models' lists them)",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="results.jsonl",
        help="results file (docs/formats.md); new records are appended, existing ones are never removed "
        "unless --overwrite is given",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--resume",
        action="store_true",
        help="skip (material, model) pairs already in --out; refuses if its records of these models were made "
        "with other settings",
    )
    mode.add_argument("--overwrite", action="store_true", help="empty --out first (its records are lost)")
    p.add_argument(
        "--skip-damaged",
        action="store_true",
        help="with --resume: skip damaged lines of --out (each is named, and moved to --out + '.damaged') "
        "instead of stopping",
    )
    p.add_argument(
        "--metric",
        choices=["ngan", "low-e2"],
        default="ngan",
        help="objective to minimise (docs/metric.md); the reported `error` is always the Ngan error",
    )
    p.add_argument(
        "--batch",
        type=int,
        default=None,
        metavar="N",
        help="materials per vmapped batch (default: the number of JAX devices)",
    )
    p.add_argument(
        "--anisotropic",
        action="store_true",
        help="fit and score every pair on the 4-D sets over (θh, φh, θd, φd) (docs/metric.md, 'Anisotropic "
        "measurement sets'); without it a pair uses them when its model or its material is anisotropic",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="fit and score on a subsampled set (stride 2 in θd, 4 in φd) instead of the standard set "
        "(docs/fitting.md)",
    )


def run(args) -> int:
    from brdffit.cli.main import EXIT_SKIPPED
    from brdffit.errors import BrdffitError

    if args.skip_damaged and not args.resume:
        raise BrdffitError("--skip-damaged goes with --resume (only a resumed run reads --out)")
    if args.batch is not None and args.batch < 1:
        raise BrdffitError(f"--batch must be ≥ 1 (got {args.batch})")
    models = []
    for name in args.model:
        models.extend(fitted_models() if name == "fitted" else [name])
    models = list(dict.fromkeys(models))
    config = FitConfig(metric=args.metric, anisotropic=args.anisotropic, **(QUICK if args.quick else {}))
    written = run_fits(
        args.data,
        models,
        args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        skip_damaged=args.skip_damaged,
        config=config,
        batch_size=args.batch,
    )
    if written:
        print(summary_table(written))
    elif not written.skipped:
        print(f"nothing to do: every (material, model) pair is already in {args.out}", file=sys.stderr)
    if written.skipped:
        n = len(written.skipped)
        print(f"brdffit fit: {n} input(s) skipped (named above); the others were fitted", file=sys.stderr)
        return EXIT_SKIPPED
    return 0
