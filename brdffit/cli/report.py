"""CLI verb `report` (docs/cli.md): Ngan-style error tables and figures (`brdffit.report.build_report`).

    brdffit report [DATA...] [--published DIR] [--out DIR] [--results FILE] [--model NAME ...]
                   [--show MATERIAL ...] [--no-render] [--quick]
"""

from __future__ import annotations

import argparse

from brdffit.report.build import DEFAULT_OUT, build_report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", nargs="*", metavar="DATA",
                        help="MERL .binary, NBRDF .h5, a directory of those, or synthetic:NAME / synthetic:all "
                             "(default: synthetic:all)")
    parser.add_argument("--published", metavar="DIR",
                        help="folder of published .fit files (Ngan et al. 2005, Löw et al. 2012, Bagher et al. "
                             "2012): compare their params' errors, each set under the metric it was fitted with "
                             "(default: no comparison)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"output folder (default: {DEFAULT_OUT} without DATA, else ./report)")
    parser.add_argument("--results", metavar="FILE",
                        help="results.jsonl of an earlier `brdffit fit`: its fits are copied into <out>/params.jsonl "
                             "(FILE is only read); missing pairs are fitted (default: fit every pair not in "
                             "<out>/params.jsonl)")
    parser.add_argument("--model", action="append", metavar="NAME", default=None,
                        help="model to fit and compare (repeatable; `brdffit models` lists them); 'default' = the "
                             "default set (default: the Ngan et al. 2005 fitted models, those tagged 'report' (ggx2) "
                             "and the models after Ngan (tag post-ngan), 20 in all; with anisotropic data also the "
                             "5 anisotropic models)")
    # the spelling before --model: kept so older command lines still run
    parser.add_argument("--models", nargs="+", action="extend", dest="model", metavar="NAME", help=argparse.SUPPRESS)
    parser.add_argument("--show", nargs="+", metavar="MATERIAL", default=None,
                        help="materials for the slice/lobe/render figures (default: one typical per class)")
    parser.add_argument("--no-render", action="store_true",
                        help="skip the sphere renders (default: render the shown materials and their best fits)")
    parser.add_argument("--quick", action="store_true",
                        help="fit and score on subsampled sets (stride (2, 2, 4)), smaller renders (default: the "
                             "standard set)")


def run(args) -> int:
    models = args.model or None  # 'default' is expanded by build_report (it depends on the data's anisotropy)
    out = args.out or (DEFAULT_OUT if not args.data else "report")
    res = build_report(args.data or None, out, models=models, published=args.published, results=args.results,
                       render=not args.no_render, quick=args.quick, show=args.show)
    best = min(res["summary"], key=lambda r: r["median"])
    print(f"wrote {res['index_md']} and {res['index_html']} ({len(res['figures'])} figures, "
          f"{len(res['table'].materials)} materials × {len(res['table'].models)} models; best by median: "
          f"{best['model']} {best['median']:.4g}) in {res['wall_seconds']:.0f} s")
    return 0
