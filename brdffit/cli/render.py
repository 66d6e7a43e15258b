"""`brdffit render`: sphere grids of fitted models against the measured reference, and the glass/metal scene.

    brdffit render DATA --model NAME [--model ...] [--results results.jsonl] [--lighting sun|studio|point]
                   [--size N] [--spp N] [--hdr out.exr|out.npy] --out grid.png
    brdffit render --scene glass-metal [--lighting ...] [--size N] [--spp N] [--hdr out.exr|out.npy]
                   --out scene.png

Model parameters come from --results (the line whose material and model match); without one the model is
fitted on the fly with `brdffit.fit.fit_material`. Errors raise `BrdffitError` subclasses (one line).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from brdffit.errors import BrdffitError
from brdffit.render.scene import LIGHTINGS, RenderError

SCENES = ("glass-metal",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "data",
        nargs="?",
        metavar="DATA",
        help="MERL .binary, NBRDF .h5, a directory of those, or synthetic:NAME (docs/formats.md)",
    )
    parser.add_argument(
        "--model",
        action="append",
        default=[],
        metavar="NAME",
        help="model to render, repeatable (--model ggx --model lambert)",
    )
    parser.add_argument(
        "--results",
        metavar="results.jsonl",
        help="take fitted params from this file (docs/formats.md); without it each model is fitted on the fly",
    )
    parser.add_argument("--lighting", choices=LIGHTINGS, default=None, help="lighting preset (default: sun)")
    parser.add_argument(
        "--size", type=int, default=None, help="pixels per sphere (default: 256; scene: image width, default 480)"
    )
    parser.add_argument(
        "--spp", type=int, default=None, help="samples per pixel (default: 64, point light 4; scene 16, point 4)"
    )
    parser.add_argument("--depth", type=int, default=5, help="reflection/refraction depth (scene)")
    parser.add_argument("--mis", choices=("power", "balance"), default="power", help="MIS heuristic")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the sampler")
    parser.add_argument("--hdr", metavar="FILE",
                        help="also write the linear HDR image: OpenEXR if it ends in .exr, else .npy")
    parser.add_argument("--scene", choices=SCENES, help="render a preset scene instead of a sphere grid")
    parser.add_argument("--out", required=True, metavar="FILE.png", help="output PNG")


def _positive(name, value):
    if value is not None and value < 1:
        raise RenderError(f"--{name} must be ≥ 1 (got {value})")


def run(args) -> int:
    _positive("size", args.size)
    _positive("spp", args.spp)
    if args.depth < 0:
        raise RenderError(f"--depth must be ≥ 0 (got {args.depth})")
    if args.scene:
        return _run_scene(args)
    if not args.data:
        raise RenderError("render needs DATA (a material to compare against) or --scene glass-metal")
    if not args.model:
        raise RenderError("render needs at least one --model NAME")
    return _run_grid(args)


def _run_scene(args) -> int:
    from brdffit.render import image
    from brdffit.render.scene import glass_metal_camera, glass_metal_scene
    from brdffit.render.trace import Renderer, Settings

    lighting = args.lighting or "sun"
    width = args.size or 480
    height = int(round(width / 1.5))
    spp = args.spp or (16 if lighting != "point" else 4)
    scene = glass_metal_scene(lighting)
    r = Renderer(
        scene,
        glass_metal_camera(width / height),
        width,
        height,
        Settings(depth=args.depth, mis=args.mis, seed=args.seed),
    )
    t0 = time.perf_counter()
    hdr = r.render(spp)
    disp = image.to_display(hdr, image.auto_exposure(hdr, key=0.22))
    image.save_png(args.out, disp)
    if args.hdr:
        image.save_hdr(args.hdr, hdr)
    print(f"wrote {args.out} ({width}x{height}, {spp} spp, {lighting}, {time.perf_counter() - t0:.1f} s)")
    return 0


def _find_result(records, material: str, model: str):
    for rec in reversed(records):  # the latest fit wins
        if rec.get("material") == material and rec.get("model") == model:
            return rec
    return None


def _fit(material, model: str):
    try:
        from brdffit.fit import fit_material
    except ImportError:
        raise RenderError(
            f"no fitted params for ({material.name}, {model}): pass --results results.jsonl "
            "(fitting on the fly needs brdffit.fit, which is not available)"
        ) from None
    return fit_material(material, model).to_json()


def _run_grid(args) -> int:
    from brdffit.data.sources import load_materials
    from brdffit.models import get_model
    from brdffit.render import compare, image
    from brdffit.render.scene import from_measured, from_result

    for name in args.model:  # fail early on an unknown model (one clear line; 'microfacet:...' names included)
        get_model(name)
    materials = load_materials(args.data)
    if not materials:
        raise RenderError(f"{args.data}: no materials found")
    if len(materials) > 8:
        raise RenderError(
            f"{args.data}: {len(materials)} materials; render at most 8 at once (name one file)"
        )
    records = []
    if args.results:
        from brdffit.results import read_results

        try:
            records = read_results(args.results)
        except (OSError, ValueError) as e:
            raise RenderError(f"{args.results}: cannot read results ({e})") from None
    lighting = args.lighting or "sun"
    size = args.size or 256
    spp = args.spp or (64 if lighting != "point" else 4)
    settings = dict(mis=args.mis, seed=args.seed)
    rows = []
    t0 = time.perf_counter()
    for mat in materials:
        ref = compare.render_sphere(from_measured(mat), lighting, size, spp, **settings)
        models = []
        for name in args.model:
            rec = _find_result(records, mat.name, name)
            if rec is None:
                if args.results:
                    raise RenderError(f"{args.results}: no line for material {mat.name!r} and model {name!r}")
                rec = _fit(mat, name)
            label = name if rec.get("error") is None else f"{name}\nNgan error {float(rec['error']):.4g}"
            hdr = compare.render_sphere(from_result(rec), lighting, size, spp, **settings)
            models.append((label, hdr))
        rows.append(compare.build_row(mat.name, ref, models))
    compare.figure(rows, args.out, lighting)
    if args.hdr:
        image.save_hdr(args.hdr, compare.hdr_mosaic(rows))
    for row in rows:
        parts = ", ".join(
            f"{label.splitlines()[0]} {de:.2f}"
            for (label, _), de in zip(row.models, row.mean_delta_e, strict=True)
        )
        print(f"{row.name}: mean ΔE2000 {parts}")
    print(
        f"wrote {args.out} ({len(rows)} material(s), {size}px, {spp} spp, {lighting}, "
        f"{time.perf_counter() - t0:.1f} s)"
    )
    return 0


__all__ = ["add_arguments", "run", "BrdffitError", "np"]
