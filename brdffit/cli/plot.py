"""`brdffit plot fresnel|ndf|lobe|slice ... --out FILE.png` (docs/cli.md).

    brdffit plot fresnel [--materials NAME ...] --out FILE.png
    brdffit plot ndf [--roughness A ...] --out FILE.png
    brdffit plot lobe DATA [--model NAME ...] [--results results.jsonl] [--theta-i 30,60] [--log] [--cosine]
                     [--plane 0,90] --out FILE.png
    brdffit plot slice DATA --model NAME [--results results.jsonl] [--phi-h [--theta-d 10]] --out FILE.png

For `lobe` and `slice` a model's params come from the last matching (material, model) line of --results;
a model with no such line is fitted on the spot with `brdffit.fit.fit_material` (default FitConfig), and
its result is printed as a results.jsonl line. `lobe` without --model plots every model that --results
holds for the material. DATA must name exactly one material (a file, or a synthetic:NAME spec).

Heavy imports (matplotlib, the data readers, the fitter) happen in `run`, so `brdffit --help` stays fast.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from brdffit.errors import BrdffitError

KINDS = ("fresnel", "ndf", "lobe", "slice")


def _names(values) -> list[str]:
    """Words from `--materials a b` or `--materials a,b` (both forms)."""
    out = []
    for v in values or []:
        out += [w.strip() for w in v.split(",") if w.strip()]
    return out


def _floats(values, what: str) -> list[float]:
    out = []
    for v in values or []:
        for w in str(v).split(","):
            if not w.strip():
                continue
            try:
                out.append(float(w))
            except ValueError:
                raise BrdffitError(f"{what}: {w.strip()!r} is not a number") from None
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="plot_kind", metavar="KIND")
    sub.required = True

    def common(p):
        p.add_argument("--out", required=True, metavar="FILE.png", help="where to write the figure (PNG)")
        p.add_argument("--dpi", type=int, default=130, help="resolution of the PNG (min 120)")

    p = sub.add_parser("fresnel", help="Fresnel reflectance of real materials (spectral n,k → sRGB)")
    p.add_argument(
        "--materials",
        nargs="+",
        metavar="NAME",
        help="materials (space or comma separated; default: copper aluminium iron diamond glass "
        "water); known: see brdffit.spectral.MATERIALS",
    )
    common(p)

    p = sub.add_parser("ndf", help="NDFs (Phong, Beckmann, GGX, GTR) at matched roughness, G1/G2, lobes")
    p.add_argument("--roughness", nargs="+", metavar="ALPHA", help="roughness α values (default: 0.2 0.5)")
    common(p)

    for kind, text in (
        ("lobe", "data vs fitted models in the plane of incidence (polar and cartesian)"),
        ("slice", "θh × θd image at φd = 90° (or θh × φh with --phi-h): data | model | difference"),
    ):
        p = sub.add_parser(kind, help=text)
        p.add_argument("data", metavar="DATA", help="a MERL .binary, an NBRDF .h5 or synthetic:NAME")
        p.add_argument(
            "--model",
            action="append",
            metavar="NAME",
            help=(
                "model to plot, repeatable (--model ward --model ggx); default: every model --results holds for "
                "the material"
                if kind == "lobe"
                else "model to plot (one)"
            ),
        )
        p.add_argument(
            "--results",
            metavar="results.jsonl",
            help="take fitted params from this file (docs/formats.md); a model not in it is fitted on the spot",
        )
        if kind == "lobe":
            p.add_argument(
                "--theta-i",
                nargs="+",
                default=["30,60"],
                metavar="DEG",
                help="incidence angles in degrees, space or comma separated",
            )
            p.add_argument("--log", action="store_true", help="logarithmic value axis")
            p.add_argument("--cosine", action="store_true", help="plot f·cos θi instead of f")
            p.add_argument(
                "--plane",
                nargs="+",
                default=["0"],
                metavar="DEG",
                help="azimuths of the planes of incidence (0: the xz plane, along an anisotropic material's "
                "tangent; 90: across it), space or comma separated; one column per plane and θi",
            )
        else:
            p.add_argument(
                "--phi-h",
                action="store_true",
                help="a θh × φh image at fixed θd (--theta-d) and φd = 90° instead: how an anisotropic "
                "material's highlight changes with the half vector's azimuth (constant for an isotropic one)",
            )
            p.add_argument("--theta-d", type=float, default=10.0, metavar="DEG",
                           help="θd of the --phi-h image (default 10)")
        common(p)


def _one_material(spec):
    from brdffit.data.sources import load_materials

    mats = load_materials(spec)
    if len(mats) != 1:
        names = ", ".join(m.name for m in mats[:6]) + (", ..." if len(mats) > 6 else "")
        raise BrdffitError(f"{spec}: gives {len(mats)} materials ({names}); plot takes one")
    return mats[0]


def _records(path) -> list[dict]:
    if path is None:
        return []
    from brdffit.results import read_results

    if not Path(path).is_file():
        raise BrdffitError(f"{path}: no such results file")
    try:
        return read_results(path)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise BrdffitError(f"{path}: not a results.jsonl file ({e})") from None


def resolve_fits(material, models, records, fit_missing: bool = True, log=None) -> list:
    """One fit per model name: the last record of `records` for (material.name, model), else a fresh fit.

    With no `models`, every model that `records` holds for the material (in first-seen order)."""
    from brdffit.models import get_model

    log = sys.stderr if log is None else log
    mine = [r for r in records if r.get("material") == material.name]
    if not models:
        models = list(dict.fromkeys(r["model"] for r in mine))
        if not models:
            where = "the results file" if records else "no --results given"
            raise BrdffitError(f"no --model given and no fits of {material.name!r} ({where})")
    fits = []
    for name in models:
        get_model(name)  # unknown model: one clear error before any work
        found = [r for r in mine if r.get("model") == name]
        if found:
            fits.append(found[-1])
            continue
        if not fit_missing:
            raise BrdffitError(f"no fit of {name!r} for {material.name!r} in the results file")
        from brdffit import fit

        print(f"brdffit plot: fitting {name} to {material.name} (not in --results) ...", file=log, flush=True)
        res = fit.fit_material(material, name)
        print(json.dumps(res.to_json()), file=log, flush=True)
        fits.append(res.to_json())
    return fits


def _print_f0_table(names) -> None:
    from brdffit import spectral

    print(f"{'material':16s} {'refractiveindex.info page':28s} {'F0 ours (linear sRGB)':24s} Hoffman 2013")
    for _n, label, src, ours, pub in spectral.f0_table(names):
        p = " ".join(f"{v:.3f}" for v in pub) if pub is not None else "—"
        print(f"{label:16s} {src:28s} {' '.join(f'{v:.3f}' for v in ours):24s} {p}")


def run(args) -> int:
    from brdffit import plots

    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise BrdffitError(f"--out {args.out}: the figure is written as PNG; give a .png file name")
    kind = args.plot_kind
    if kind == "fresnel":
        from brdffit import spectral

        names = _names(args.materials) or list(plots.FRESNEL_MATERIALS)
        names = [spectral.material(n).name for n in names]
        fig = plots.plot_fresnel(names)
        _print_f0_table(names)
    elif kind == "ndf":
        rough = _floats(args.roughness, "--roughness") or [0.2, 0.5]
        fig = plots.plot_ndf(rough)
    else:
        material = _one_material(args.data)
        models = list(dict.fromkeys(args.model or []))
        fits = resolve_fits(material, models, _records(args.results))
        if kind == "lobe":
            theta = _floats(args.theta_i, "--theta-i")
            planes = _floats(args.plane, "--plane")
            fig = plots.plot_lobe(material, fits, theta_i=theta, log=args.log, cosine=args.cosine, planes=planes)
        else:
            if len(fits) != 1:
                raise BrdffitError(f"plot slice shows one model; got {len(fits)} ({', '.join(models)})")
            if args.phi_h:
                if not 0.0 <= args.theta_d < 90.0:
                    raise BrdffitError(f"--theta-d must be in [0, 90) degrees, got {args.theta_d:g}")
                fig = plots.plot_phi_slice(material, fits[0], theta_d_deg=args.theta_d)
            else:
                fig = plots.plot_slice(material, fits[0])
    fig.set_dpi(max(int(args.dpi), 120))
    out.parent.mkdir(parents=True, exist_ok=True)
    plots.save(fig, out)
    print(f"wrote {out}")
    return 0
