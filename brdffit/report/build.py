"""`brdffit report`: Ngan-style error tables and figures for a set of materials (DESIGN.md §5, §8).

    brdffit report [DATA...] [--published DIR] [--out DIR] [--results FILE] [--models NAME ...]
                   [--show MATERIAL ...] [--no-render] [--quick]

With no DATA the report runs on `synthetic:all` (the embedded bank, no downloads) into `reports/synthetic`.
Every model is fitted to every material with `brdffit.batch.run_fits`, resuming into `<out>/params.jsonl`,
so a rerun only rebuilds the report (`--results FILE` seeds that file with the fits of an earlier
`brdffit fit` run; FILE itself is only read). The output folder holds

- `index.md` (GitHub-readable) and `index.html` (self-contained: the figures embedded as base64),
- `errors.csv`: one row per material, the Ngan error of each model (`ngan:MODEL`, = `error` of its
  params.jsonl line), Löw et al. 2012 E2 recomputed from the params on the standard set (`e2:MODEL`) and,
  with `--published DIR`, the published params' Ngan error on the same data as given (`published:MODEL`)
  and with their G, B rescaled by 1.15, 1.66 (`published_gb:MODEL`),
- `summary.csv`: per model median / mean / 90th-percentile error and the number of materials it is best on,
- `params.jsonl` and the PNG figures under `figures/`.

Every number in the text (rankings, half-vector vs mirror lobes, the gain of two GGX lobes, the published
comparison) is computed from the table; nothing is written by hand.
"""

from __future__ import annotations

import argparse
import base64
import csv
import datetime
import functools
import html
import importlib.resources
import math
import os
import platform
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdffit.errors import BrdffitError, DataError

GB_SCALE = (1.0, 1.15, 1.66)  # MERL's per-channel factors of G and B relative to R (DESIGN §6)
CLASSES = ("diffuse", "plastic", "metal", "fabric", "paint", "other")
FIGURE_CLASSES = ("diffuse", "plastic", "metal", "fabric", "paint")
HALF_MIRROR = (("blinn-phong", "phong"), ("ward", "lafortune"), ("cook-torrance", "lafortune"))
TWO_LOBE = {"ggx2"}
DEFAULT_OUT = "reports/synthetic"
RENDER_SIZE, RENDER_SPP = 96, 16
QUICK_RENDER_SIZE, QUICK_RENDER_SPP = 64, 8
N_SHOWN_FITS = 3  # fits drawn beside the data in the lobe plots and sphere renders


def default_models() -> list[str]:
    """The 11 fitted models of DESIGN §4 plus the two-lobe `ggx2`."""
    from brdffit.models import fitted_models

    out = list(fitted_models())
    return out + [m for m in ("ggx2",) if m not in out]


def report_config():
    """Fit config of the fits the report makes itself: the fitter's defaults (grid starts and LM on the
    (1, 3, 6) subset, LM polish on the full standard set), so every table number is the optimum on the
    standard set of DESIGN §5."""
    from brdffit.fit import FitConfig

    return FitConfig()


def model_configs(quick: bool = False) -> dict:
    """Per-model overrides of the report's fit config. He's lobe costs ~30× a GGX evaluation (a series per
    bin), so it is polished on every other θd and φd bin (227k of the 910k bins, the same sets its recovery
    test uses); its error, like every fit's, is then recomputed on the standard set (`Table.ngan`)."""
    from brdffit.fit import FitConfig

    if quick:
        return {}
    return {"he": FitConfig(full_stride=(1, 2, 2), coarse_stride=(1, 4, 8))}


def quick_config():
    """`--quick`: everything on subsampled sets (fits and their errors on the stride (2, 2, 4) subset)."""
    from brdffit.fit import FitConfig

    return FitConfig(full_stride=(2, 2, 4), coarse_stride=(2, 4, 8))


# ---------------------------------------------------------------------------------------------------------
# Material classes


@functools.cache
def merl_classes(path: str | None = None) -> dict[str, str]:
    """MERL material name -> class (diffuse | plastic | metal | fabric | paint | other): the table shipped in the
    package (`brdffit/data/merl_classes.csv`, read through importlib.resources so an installed wheel has it),
    or the CSV at `path`."""
    p = Path(path) if path else importlib.resources.files("brdffit.data") / "merl_classes.csv"
    if not p.is_file():
        raise BrdffitError(f"{p}: no such material-class table (expected a CSV with columns material,class)")
    with p.open(newline="", encoding="utf-8") as fh:
        return {row["material"]: row["class"] for row in csv.DictReader(fh)}


def material_class(material) -> str:
    """Class of a `brdffit.data.sources.Material`: the synthetic bank's own, else the MERL class table."""
    if material.kind == "synthetic":
        from brdffit.data import synthetic

        try:
            return synthetic.material_class(material.name)
        except KeyError:
            return "other"
    return merl_classes().get(material.name, "other")


# ---------------------------------------------------------------------------------------------------------
# Numbers


def _f(x) -> float:
    return float("nan") if x is None else float(x)


def _fmt(x, digits: int = 4) -> str:
    if x is None or not np.isfinite(x):
        return "–"
    return f"{x:.{digits}g}"


def _pct(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{100 * x:.1f}%"


@dataclass
class Table:
    """The report's numbers: per (material, model) the record, its Ngan error, the standard-set recomputation
    and E2, and per (material, Ngan model) the published params' errors."""

    materials: list[str]
    classes: dict[str, str]
    models: list[str]
    records: dict = field(default_factory=dict)  # (material, model) -> params.jsonl record
    ngan: dict = field(default_factory=dict)  # -> Ngan error of the record's params on the standard set
    fit_error: dict = field(default_factory=dict)  # -> `error` of the record (the fitter's set; NaN if null)
    e2: dict = field(default_factory=dict)  # -> Löw E2 on the standard set
    published: dict = field(default_factory=dict)  # (material, model) -> published params' Ngan error
    published_gb: dict = field(default_factory=dict)  # -> same with G, B × GB_SCALE
    published_params: dict = field(default_factory=dict)
    channel_scale: dict = field(default_factory=dict)  # -> least-squares per-channel scale of the published fit

    def column(self, model: str, kind: str = "ngan") -> np.ndarray:
        d = getattr(self, kind)
        return np.array([d.get((m, model), np.nan) for m in self.materials], dtype=float)

    def best_model(self, material: str, models=None) -> str | None:
        """The model with the lowest error on `material` (ties: the first in model order)."""
        cands = [m for m in (models or self.models) if np.isfinite(self.ngan.get((material, m), np.nan))]
        return min(cands, key=lambda m: self.ngan[(material, m)]) if cands else None

    def ranked_fits(self, material: str, n: int) -> list[dict]:
        ms = sorted((m for m in self.models if np.isfinite(self.ngan.get((material, m), np.nan))),
                    key=lambda m: self.ngan[(material, m)])
        # the records with the table's (standard-set) error, which the figures and the text show
        return [dict(self.records[(material, m)], error=self.ngan[(material, m)]) for m in ms[:n]]


def summary(table: Table) -> list[dict]:
    """Per model: n, median / mean / 90th-percentile Ngan error, materials where it is best (among all models,
    and among the one-lobe models), median E2, converged and at-bound counts, median seconds per fit."""
    single = [m for m in table.models if m not in TWO_LOBE]
    best_all = {m: 0 for m in table.models}
    best_single = {m: 0 for m in table.models}
    for mat in table.materials:
        b = table.best_model(mat)
        if b:
            best_all[b] += 1
        b = table.best_model(mat, single)
        if b:
            best_single[b] += 1
    rows = []
    for m in table.models:
        e = table.column(m)
        e = e[np.isfinite(e)]
        e2 = table.column(m, "e2")
        e2 = e2[np.isfinite(e2)]
        recs = [table.records[(k, m)] for k in table.materials if (k, m) in table.records]
        rows.append({
            "model": m,
            "n": int(e.size),
            "median": float(np.median(e)) if e.size else math.nan,
            "mean": float(np.mean(e)) if e.size else math.nan,
            "p90": float(np.percentile(e, 90)) if e.size else math.nan,
            "best": best_all[m],
            "best_one_lobe": best_single[m] if m not in TWO_LOBE else None,
            "median_e2": float(np.median(e2)) if e2.size else math.nan,
            "converged": sum(bool(r.get("converged")) for r in recs),
            "at_bound": sum(bool(r.get("at_bound")) for r in recs),
            "median_seconds": float(np.median([_f(r.get("seconds")) for r in recs])) if recs else math.nan,
        })
    return rows


def rank_key(row: dict):
    """How models are ranked: median Ngan error, ties (e.g. ggx2 = ggx where the second lobe switches off)
    broken by the mean."""
    return (row["median"], row["mean"])


def half_vs_mirror(table: Table) -> list[dict]:
    """Per pairing (half-vector model, mirror model): n, wins of the half-vector lobe, median and geometric-
    mean error ratio half / mirror."""
    out = []
    for half, mirror in HALF_MIRROR:
        if half not in table.models or mirror not in table.models:
            continue
        a, b = table.column(half), table.column(mirror)
        ok = np.isfinite(a) & np.isfinite(b) & (b > 0) & (a > 0)
        if not ok.any():
            continue
        r = a[ok] / b[ok]
        out.append({"half": half, "mirror": mirror, "n": int(ok.sum()), "wins": int(np.sum(a[ok] < b[ok])),
                    "median_ratio": float(np.median(r)), "geomean_ratio": float(np.exp(np.mean(np.log(r)))),
                    "median_half": float(np.median(a[ok])), "median_mirror": float(np.median(b[ok]))})
    return out


def two_lobe_gain(table: Table, one: str = "ggx", two: str = "ggx2") -> list[dict]:
    """Per class (and 'all'): n, median ratio E(two)/E(one), the material with the largest gain, and the number
    of materials where the second lobe lowers the error by more than 10%."""
    if one not in table.models or two not in table.models:
        return []
    rows = []
    groups = [(c, [m for m in table.materials if table.classes[m] == c]) for c in CLASSES]
    groups = [(c, ms) for c, ms in groups if ms] + [("all", list(table.materials))]
    for cls, mats in groups:
        pairs = [(m, table.ngan.get((m, two), np.nan), table.ngan.get((m, one), np.nan)) for m in mats]
        pairs = [(m, a, b) for m, a, b in pairs if np.isfinite(a) and np.isfinite(b) and b > 0]
        if not pairs:
            continue
        r = np.array([a / b for _, a, b in pairs])
        k = int(np.argmin(r))
        rows.append({"class": cls, "n": len(pairs), "median_ratio": float(np.median(r)),
                     "min_ratio": float(r[k]), "min_material": pairs[k][0],
                     "helps": int(np.sum(r < 0.9)), "worse": int(np.sum(r > 1.0 + 1e-9))})
    return rows


def class_medians(table: Table) -> list[tuple[str, int, dict]]:
    """Per class: (class, n, {model: median Ngan error})."""
    out = []
    for c in CLASSES:
        mats = [m for m in table.materials if table.classes[m] == c]
        if not mats:
            continue
        med = {}
        for model in table.models:
            v = np.array([table.ngan.get((m, model), np.nan) for m in mats])
            v = v[np.isfinite(v)]
            med[model] = float(np.median(v)) if v.size else math.nan
        out.append((c, len(mats), med))
    return out


def published_comparison(table: Table) -> list[dict]:
    """Per Ngan model with published params: n, medians of ours / published / published (G, B rescaled), the
    median ratios ours/published and the number of materials where ours is higher."""
    from brdffit.data.published import NGAN_CLASSES

    rows = []
    for model in [v[0] for v in NGAN_CLASSES.values()]:
        mats = [m for m in table.materials if (m, model) in table.published
                and np.isfinite(table.ngan.get((m, model), np.nan))]
        if not mats:
            continue
        ours = np.array([table.ngan[(m, model)] for m in mats])
        pub = np.array([table.published[(m, model)] for m in mats])
        gb = np.array([table.published_gb[(m, model)] for m in mats])
        rows.append({"model": model, "n": len(mats), "median_ours": float(np.median(ours)),
                     "median_published": float(np.nanmedian(pub)), "median_published_gb": float(np.nanmedian(gb)),
                     "ratio": float(np.nanmedian(ours / pub)), "ratio_gb": float(np.nanmedian(ours / gb)),
                     "worse": int(np.sum(ours > pub)), "worse_gb": int(np.sum(ours > gb))})
    return rows


def _shape_text(model_name: str, params: dict) -> str:
    from brdffit.models import get_model

    model = get_model(model_name)
    names = [p.name for p in getattr(model, "shape_params", ())]
    return ", ".join(f"{n} {float(params[n]):.3g}" for n in names if n in params and not isinstance(params[n], list))


def _outside_bounds(model_name: str, params: dict) -> list[str]:
    """Published shape params that our fit cannot reach (outside the model's bounds)."""
    from brdffit.models import get_model

    model = get_model(model_name)
    out = []
    for p in getattr(model, "shape_params", ()):
        if p.name not in params or isinstance(params[p.name], list):
            continue
        v = float(params[p.name])
        if model_name == "lafortune" and p.name in ("cxy", "cz"):
            # (cxy, cz) matters only up to a common positive scale; we fit its direction with cz ≥ 0
            if p.name == "cz" and v < 0:
                out.append(f"cz = {v:.3g} < 0 (we fit cz ≥ 0)")
            continue
        if v < p.lower or v > p.upper:
            out.append(f"{p.name} = {v:.3g} outside our bounds [{p.lower:g}, {p.upper:g}]")
    return out


def ours_above_published(table: Table) -> list[dict]:
    """Every (material, model) where our error is above the published params' (as given or G, B rescaled),
    with an explanation computed from the two fits."""
    rows = []
    for (mat, model), pub in sorted(table.published.items()):
        ours = table.ngan.get((mat, model), np.nan)  # same set as the published params' errors
        gb = table.published_gb.get((mat, model), np.nan)
        if not np.isfinite(ours) or mat not in table.classes:
            continue
        ref = np.nanmin([pub, gb])
        if not ours > ref:
            continue
        rec = table.records[(mat, model)]
        pp = table.published_params[(mat, model)]
        why = []
        if rec.get("at_bound"):
            vals = ", ".join(f"{n} = {float(rec['params'][n]):.3g}" for n in rec["at_bound"]
                             if n in rec["params"] and not isinstance(rec["params"][n], list))
            why.append(f"our fit stopped at a bound ({vals or ', '.join(rec['at_bound'])})")
        outside = _outside_bounds(model, pp)
        if outside:
            why.append("published " + "; ".join(outside))
        if not rec.get("converged"):
            why.append(f"our LM did not converge ({rec.get('iterations')} iterations)")
        rel = ours / ref - 1.0
        if not why:
            if rel < 0.01:
                why.append(f"within {rel:.2%}: the optimiser's tolerance on a flat objective")
            else:
                why.append(f"another local minimum: published {_shape_text(model, pp)} vs ours "
                           f"{_shape_text(model, rec['params'])}")
        rows.append({"material": mat, "model": model, "ours": ours, "published": pub, "published_gb": gb,
                     "excess": rel, "why": "; ".join(why)})
    return rows


# ---------------------------------------------------------------------------------------------------------
# Evaluation on the standard set


@functools.cache
def _evaluator(model_name: str):
    import jax

    from brdffit.models import get_model

    model = get_model(model_name)
    return jax.jit(lambda p, wi, wo: model.eval(p, wi, wo))


def _model_values(model_name: str, params: dict, mset):
    from brdffit.models import get_model

    model = get_model(model_name)
    p = model.params_from({k: v for k, v in params.items() if k in model.param_names})
    return _evaluator(model_name)(p, mset.wi, mset.wo)


@functools.cache
def _scorer():
    import jax
    import jax.numpy as jnp

    from brdffit import metrics

    @jax.jit
    def score(f, data, mset):
        ngan = metrics.ngan_error(f, data, mset)
        e2 = metrics.low_e2(f, data, mset)
        gb = metrics.ngan_error(f * jnp.asarray(GB_SCALE), data, mset)
        # least-squares per-channel scale s_c of the model against the data (same weights as the metric)
        ok = metrics.valid_mask(data)
        q = jnp.where(ok, mset.weight, 0.0)[:, None] * mset.cos_i[:, None] ** 2
        d = jnp.where(ok[:, None], data, 0.0)
        fm = jnp.where(ok[:, None], f, 0.0)
        scale = jnp.sum(q * fm * d, axis=0) / jnp.maximum(jnp.sum(q * fm * fm, axis=0), 1e-300)
        return ngan, e2, gb, scale

    return score


def evaluate(table: Table, materials, published: dict | None, stream=None) -> None:
    """Fill the standard-set columns of `table`: E2 and a recomputed Ngan error of every fit and the errors of
    the published params (as given and G, B rescaled), one standard-set sampling per material."""
    import jax.numpy as jnp

    from brdffit.measure import standard_set

    mset = standard_set()
    score = _scorer()
    for i, mat in enumerate(materials):
        if stream is not None:
            stream.write(f"\rscoring on the standard set: {i + 1}/{len(materials)} {mat.name:<30}")
            stream.flush()
        data = jnp.asarray(mat.sample(mset))
        for model in table.models:
            rec = table.records.get((mat.name, model))
            if rec is None:
                continue
            ngan, e2, _, _ = score(_model_values(model, rec["params"], mset), data, mset)
            table.ngan[(mat.name, model)] = float(ngan)
            table.e2[(mat.name, model)] = float(e2)
        for (pm, model), params in (published or {}).items():
            if pm != mat.name:
                continue
            ngan, _, gb, scale = score(_model_values(model, params, mset), data, mset)
            table.published[(pm, model)] = float(ngan)
            table.published_gb[(pm, model)] = float(gb)
            table.channel_scale[(pm, model)] = tuple(float(s) for s in np.asarray(scale))
            table.published_params[(pm, model)] = params
    if stream is not None:
        stream.write("\n")


# ---------------------------------------------------------------------------------------------------------
# The document: one list of blocks written as Markdown and as self-contained HTML


_INLINE = [
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"\[([^\]]+)\]\(([^)]+)\)"), r'<a href="\2">\1</a>'),
]


def _inline_html(text: str) -> str:
    s = html.escape(text, quote=False)
    for rx, rep in _INLINE:
        s = rx.sub(rep, s)
    return s


class Doc:
    def __init__(self):
        self.blocks: list[tuple] = []

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def code(self, text: str):
        self.blocks.append(("code", text))

    def ul(self, items):
        items = list(items)
        if items:
            self.blocks.append(("ul", items))

    def table(self, header, rows, align=None):
        self.blocks.append(("table", list(header), [list(r) for r in rows], align))

    def img(self, relpath: str, caption: str):
        self.blocks.append(("img", relpath, caption))

    def to_md(self) -> str:
        out = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                out.append("#" * b[1] + " " + b[2])
            elif kind == "p":
                out.append(b[1])
            elif kind == "code":
                out.append("```\n" + b[1] + "\n```")
            elif kind == "ul":
                out.append("\n".join(f"- {it}" for it in b[1]))
            elif kind == "table":
                header, rows, align = b[1], b[2], b[3] or ["l"] + ["r"] * (len(b[1]) - 1)
                cell = lambda x: str(x).replace("|", "\\|")
                lines = ["| " + " | ".join(cell(h) for h in header) + " |",
                         "|" + "|".join("---:" if a == "r" else ":---" for a in align) + "|"]
                lines += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
                out.append("\n".join(lines))
            elif kind == "img":
                out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        return "\n\n".join(out) + "\n"

    def to_html(self, root: Path, title: str) -> str:
        body = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                body.append(f"<h{b[1]}>{_inline_html(b[2])}</h{b[1]}>")
            elif kind == "p":
                body.append(f"<p>{_inline_html(b[1])}</p>")
            elif kind == "code":
                body.append(f"<pre>{html.escape(b[1])}</pre>")
            elif kind == "ul":
                body.append("<ul>" + "".join(f"<li>{_inline_html(it)}</li>" for it in b[1]) + "</ul>")
            elif kind == "table":
                header, rows, align = b[1], b[2], b[3] or ["l"] + ["r"] * (len(b[1]) - 1)
                st = lambda a: ' class="r"' if a == "r" else ""
                head = "".join(f"<th{st(a)}>{_inline_html(str(h))}</th>" for h, a in zip(header, align, strict=True))
                t = ["<table><thead><tr>" + head + "</tr></thead><tbody>"]
                for r in rows:
                    t.append("<tr>" + "".join(f"<td{st(a)}>{_inline_html(str(x))}</td>"
                                              for x, a in zip(r, align, strict=True)) + "</tr>")
                body.append("".join(t) + "</tbody></table>")
            elif kind == "img":
                data = base64.b64encode((root / b[1]).read_bytes()).decode("ascii")
                body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b[2])}">'
                            f"<figcaption>{_inline_html(b[2])}</figcaption></figure>")
        css = ("body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1180px;"
               "margin:2em auto;padding:0 1em;line-height:1.45;color:#222}table{border-collapse:collapse;"
               "margin:1em 0;font-size:0.88em}th,td{border:1px solid #ccc;padding:3px 7px}th{background:#f2f2f2}"
               ".r{text-align:right}pre{background:#f6f6f6;padding:0.8em;overflow-x:auto}img{max-width:100%}"
               "figure{margin:1.2em 0}figcaption{font-size:0.9em;color:#555}code{background:#f3f3f3;"
               "padding:0 3px}")
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(title)}</title><style>{css}</style></head><body>\n"
                + "\n".join(body) + "\n</body></html>\n")


# ---------------------------------------------------------------------------------------------------------
# Inputs: fits (run_fits with resume), published params


def _seed_results(out_jsonl: Path, results, materials, models, stream) -> int:
    """Copy the (material, model) fits of `results` that `out_jsonl` lacks into it (the latest line of each
    pair wins); `results` is only read. Returns the number of lines copied."""
    from brdffit import results as results_io

    if results is None:
        return 0
    src = Path(results)
    if not src.is_file():
        raise DataError(f"{src}: --results file not found")
    if out_jsonl.exists() and src.resolve() == out_jsonl.resolve():
        return 0
    out_jsonl.parent.mkdir(parents=True, exist_ok=True)
    results_io.repair(out_jsonl)
    have = results_io.done_pairs(out_jsonl)
    names, wanted = {m.name for m in materials}, set(models)
    latest = {}
    for rec in results_io.read_results(src):
        key = (rec.get("material"), rec.get("model"))
        if key[0] in names and key[1] in wanted and key not in have:
            latest[key] = rec
    for rec in latest.values():
        results_io.append_result(out_jsonl, rec)
    if latest:
        stream.write(f"took {len(latest)} fits from {src}\n")
    return len(latest)


def _load_table(out_jsonl: Path, materials, models) -> Table:
    from brdffit import results as results_io

    latest = {}
    for rec in results_io.read_results(out_jsonl):
        latest[(rec["material"], rec["model"])] = rec
    t = Table([m.name for m in materials], {m.name: material_class(m) for m in materials}, list(models))
    for m in materials:
        for model in models:
            rec = latest.get((m.name, model))
            if rec is not None:
                t.records[(m.name, model)] = rec
                t.fit_error[(m.name, model)] = _f(rec.get("error"))
    return t


def _published_for(directory, materials, models) -> dict:
    from brdffit.data.published import load_published

    pub = load_published(directory)
    names = {m.name for m in materials}
    return {k: v for k, v in pub.items() if k[0] in names and k[1] in models}


def _choose(table: Table, show) -> list[tuple[str, str]]:
    """Materials for the per-material figures: `show` if given, else per class of FIGURE_CLASSES the material
    whose best error is the class median (a typical member). Returns [(material, why)]."""
    if show:
        unknown = [s for s in show if s not in table.classes]
        if unknown:
            raise DataError(f"--show: {', '.join(unknown)} not among the report's materials")
        return [(s, "chosen with --show") for s in show]
    out = []
    for c in FIGURE_CLASSES:
        mats = [m for m in table.materials if table.classes[m] == c and table.best_model(m)]
        if not mats:
            continue
        mats.sort(key=lambda m: table.ngan[(m, table.best_model(m))])
        why = (f"the only {c} material" if len(mats) == 1 else
               f"the median of the {len(mats)} {c} materials by best-fit error")
        out.append((mats[(len(mats) - 1) // 2], why))
    return out


def _machine() -> dict:
    import jax

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {"platform": platform.platform(), "cpu": cpu, "cpu_count": os.cpu_count(), "usable_cpus": usable,
            "jax": jax.__version__, "devices": ", ".join(str(d) for d in jax.devices()),
            "python": platform.python_version()}


def _config_text(config) -> str:
    if config is None:
        return "–"
    return (f"coarse stride {tuple(config.coarse_stride)}, full stride {tuple(config.full_stride)}, "
            f"polish {'on' if config.polish else 'off'}, "
            f"{_or_model(config.grid_points)} grid starts, {_or_model(config.n_starts)} LM runs, "
            f"max {config.max_steps} steps")


def _or_model(value) -> str:
    return "the model's" if value is None else str(value)


# ---------------------------------------------------------------------------------------------------------
# The report


def build_report(
    data_specs=None,
    out=DEFAULT_OUT,
    models=None,
    published=None,
    results=None,
    render: bool = True,
    quick: bool = False,
    config=None,
    show=None,
    stream=None,
) -> dict:
    """Fit (resuming into `<out>/params.jsonl`), score, plot and write the report; returns a dict with the
    paths written (`index_md`, `index_html`, `errors_csv`, `summary_csv`, `params`, `figures`), the `summary`
    rows, `wall_seconds` and the `table`."""
    from brdffit.batch import run_fits
    from brdffit.data.sources import load_materials
    from brdffit.models import get_model

    t_start, cpu_start = time.perf_counter(), time.process_time()
    load_start = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    stream = stream if stream is not None else sys.stderr
    specs = list(data_specs) if data_specs else ["synthetic:all"]
    models = list(dict.fromkeys(models or default_models()))
    for m in models:
        get_model(m)
    if config is None:
        config = quick_config() if quick else report_config()
    out = Path(out)
    figdir = out / "figures"
    out_jsonl = out / "params.jsonl"

    materials = load_materials(specs)
    seeded = _seed_results(out_jsonl, results, materials, models, stream)
    t0 = time.perf_counter()
    written = run_fits(specs, models, out_jsonl, resume=True, config=config, stream=stream,
                       model_configs=model_configs(quick))
    t_fit = time.perf_counter() - t0
    table = _load_table(out_jsonl, materials, models)
    missing = [(m, k) for m in table.materials for k in models if (m, k) not in table.records]
    if missing:
        raise BrdffitError(f"{out_jsonl}: no fit for {len(missing)} pair(s), e.g. {missing[0]}")

    pub_params = _published_for(published, materials, models) if published else None
    t0 = time.perf_counter()
    evaluate(table, materials, pub_params, stream)
    t_eval = time.perf_counter() - t0

    # ---- numbers
    summ = summary(table)
    by_median = sorted(summ, key=rank_key)
    best = by_median[0]["model"]
    hm = half_vs_mirror(table)
    gain = two_lobe_gain(table)
    pubcmp = published_comparison(table) if pub_params else []
    above = ours_above_published(table) if pub_params else []
    chosen = _choose(table, show)

    # ---- figures
    from brdffit.report import figures as rf

    t0 = time.perf_counter()
    figdir.mkdir(parents=True, exist_ok=True)
    for old in figdir.glob("*.png"):  # figures of an earlier build (the chosen materials may differ)
        old.unlink()
    style = rf.model_style(models)
    figs = {}
    figs["sorted"] = rf.sorted_errors(table.materials, table.ngan, models, best, style,
                                      figdir / "sorted_errors.png")
    figs["half"] = rf.half_vs_mirror([(r["half"], r["mirror"]) for r in hm], table.ngan, table.materials,
                                     table.classes, figdir / "half_vs_mirror.png")
    figs["two"] = rf.two_lobes(table.materials, table.ngan, table.classes, figdir / "ggx2_vs_ggx.png")
    if pub_params:
        figs["pub"] = rf.published_scatter([r["model"] for r in pubcmp], table.materials, table.ngan,
                                           table.published, table.published_gb, figdir / "published.png")
    mat_by_name = {m.name: m for m in materials}
    per_mat = {}
    for name, _ in chosen:
        mat = mat_by_name[name]
        fits = table.ranked_fits(name, N_SHOWN_FITS)
        stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
        per_mat[name] = {
            "slice": rf.material_slice(mat, fits[0], figdir / f"slice_{stem}.png"),
            "fits": fits,
        }
        per_mat[name]["lobes"], per_mat[name]["lobes_log"] = rf.material_lobes(mat, fits, figdir / f"lobes_{stem}.png")
    t_fig = time.perf_counter() - t0
    t0 = time.perf_counter()
    size, spp = (QUICK_RENDER_SIZE, QUICK_RENDER_SPP) if quick else (RENDER_SIZE, RENDER_SPP)
    if render:
        for name, _ in chosen:
            stream.write(f"\rrendering spheres: {name:<30}")
            stream.flush()
            stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
            path, de = rf.material_spheres(mat_by_name[name], per_mat[name]["fits"], figdir / f"spheres_{stem}.png",
                                           size, spp)
            per_mat[name]["spheres"], per_mat[name]["delta_e"] = path, de
        stream.write("\n")
    t_render = time.perf_counter() - t0

    # ---- files
    _write_errors_csv(out / "errors.csv", table, bool(pub_params))
    _write_summary_csv(out / "summary.csv", summ)
    wall = time.perf_counter() - t_start
    timing = {"fit": t_fit, "eval": t_eval, "figures": t_fig, "render": t_render, "wall": wall,
              "new_fits": len(written), "seeded": seeded, "config": config,
              "model_configs": model_configs(quick),
              "cpu": time.process_time() - cpu_start, "load": load_start}
    doc = _document(table, specs, materials, summ, hm, gain, pubcmp, above, chosen, per_mat, figs, out,
                    timing, pub_params is not None, published, render, (size, spp))
    (out / "index.md").write_text(doc.to_md(), encoding="utf-8")
    (out / "index.html").write_text(doc.to_html(out, "brdffit report"), encoding="utf-8")
    files = sorted(figdir.glob("*.png"))
    return {"index_md": out / "index.md", "index_html": out / "index.html", "errors_csv": out / "errors.csv",
            "summary_csv": out / "summary.csv", "params": out_jsonl, "figures": files, "summary": summ,
            "wall_seconds": wall, "table": table}


def _write_errors_csv(path: Path, table: Table, with_published: bool) -> None:
    from brdffit.data.published import NGAN_CLASSES

    pub_models = [v[0] for v in NGAN_CLASSES.values() if v[0] in table.models] if with_published else []
    header = ["material", "class"] + [f"ngan:{m}" for m in table.models] + [f"e2:{m}" for m in table.models]
    header += [f"published:{m}" for m in pub_models] + [f"published_gb:{m}" for m in pub_models]
    cell = lambda d, key: repr(float(d[key])) if key in d and np.isfinite(d[key]) else ""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for mat in table.materials:
            row = [mat, table.classes[mat]]
            row += [cell(table.ngan, (mat, m)) for m in table.models]
            row += [cell(table.e2, (mat, m)) for m in table.models]
            row += [cell(table.published, (mat, m)) for m in pub_models]
            row += [cell(table.published_gb, (mat, m)) for m in pub_models]
            w.writerow(row)


def _write_summary_csv(path: Path, rows: list[dict]) -> None:
    keys = ["model", "n", "median", "mean", "p90", "best", "best_one_lobe", "median_e2", "converged", "at_bound",
            "median_seconds"]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow(["" if r[k] is None else (repr(r[k]) if isinstance(r[k], float) else r[k]) for k in keys])


# ---------------------------------------------------------------------------------------------------------
# Text


def _data_text(specs, materials) -> list[str]:
    kinds = {m.kind for m in materials}
    n = len(materials)
    out = [f"{n} materials from {', '.join(f'`{s}`' for s in specs)}."]
    if "nbrdf" in kinds:
        out.append("NBRDF networks (Sztrajman et al. 2021, \"Neural BRDF Representation and Importance "
                   "Sampling\"): one small MLP per MERL material, trained on the MERL measurements (Matusik et al. "
                   "2003). They approximate MERL — the fits here are fits to the networks, evaluated at the MERL "
                   "bin centres, not to the raw measurements.")
    if "merl" in kinds:
        out.append("MERL `.binary` measurements (Matusik et al. 2003), looked up per bin, with MERL's per-channel "
                   "scale factors 1/1500, 1.15/1500, 1.66/1500 (R, G, B).")
    if "synthetic" in kinds:
        out.append("The embedded synthetic bank (`brdffit.data.synthetic`): targets built from models outside "
                   "the fitted family (two lobes, Oren–Nayar bases, conductor Fresnel from spectral n,k, GTR "
                   "tails, Disney sheen/clearcoat, retro-reflection), sampled on the standard set — no download.")
    return out


METRIC_TEXT = (
    "E = sqrt( Σ_b w_b Σ_c [cos θi,b · (f_p,c(b) − f_c(b))]² / (3 Σ_b w_b) )\n"
    "  b: the MERL bin centres with θi < 80° and θo < 80° (φh = 0),\n"
    "     θh_i = ((i + ½)/90)² · π/2, θd_j = (j + ½)/90 · π/2, φd_k = (k + ½)/180 · π,\n"
    "  w_b = sin θh · Δθh_i · sin θd · cos θd · Δθd · Δφd,  Δθh_i = ((i+1)² − i²)/90² · π/2,  Δθd = Δφd = π/180,\n"
    "  c: R, G, B; bins whose data is negative or non-finite are dropped.\n"
    "Löw E2 = sqrt( Σ_b w_b Σ_c [ln(1 + f_p,c cos θi) − ln(1 + f_c cos θi)]² / (3 Σ_b w_b) ), same bins."
)


def _conclusions(table, summ, hm, gain, pubcmp) -> list[str]:
    out = []
    by = sorted(summ, key=rank_key)
    first, second = by[0], by[1] if len(by) > 1 else None
    n = len(table.materials)
    txt = f"**{first['model']}** ranks first by median Ngan error ({_fmt(first['median'])}"
    if second:
        lower = 1.0 - first["median"] / second["median"] if second["median"] > 0 else math.nan
        a, b = table.column(first["model"]), table.column(second["model"])
        ok = np.isfinite(a) & np.isfinite(b)
        wins = int(np.sum(a[ok] < b[ok]))
        txt += (f"), {_pct(lower)} below the runner-up **{second['model']}** ({_fmt(second['median'])}); "
                f"it is lower than {second['model']} on {wins} of {int(ok.sum())} materials and the best of all "
                f"{len(summ)} models on {first['best']} of {n}.")
    out.append(txt)
    single = [r for r in by if r["model"] not in TWO_LOBE]
    if single and single[0]["model"] != first["model"]:
        s = single[0]
        out.append(f"The best one-lobe model is **{s['model']}** (median {_fmt(s['median'])}, best one-lobe model "
                   f"on {s['best_one_lobe']} of {n} materials).")
    out.append("Ranking by median error: " + " < ".join(f"{r['model']} ({_fmt(r['median'], 3)})" for r in by) + ".")
    by_e2 = sorted(summ, key=lambda r: r["median_e2"])
    top = [r["model"] for r in by[:3]]
    top_e2 = [r["model"] for r in by_e2[:3]]
    out.append(f"By Löw E2 (log residuals) the top {len(top_e2)} are {', '.join(top_e2)} "
               + ("— the same as by the Ngan error." if top == top_e2 else f"(by the Ngan error: {', '.join(top)})."))
    if hm:
        won = [r for r in hm if r["median_ratio"] < 1.0]
        parts = [f"{r['half']} vs {r['mirror']}: half-vector lower on {r['wins']}/{r['n']}, median ratio "
                 f"{r['median_ratio']:.3g}" for r in hm]
        verdict = ("Half-vector lobes beat mirror lobes in every pairing, as Ngan et al. 2005 found"
                   if len(won) == len(hm) else
                   "Half-vector lobes do not beat mirror lobes in every pairing, unlike Ngan et al. 2005's finding"
                   if won else "Mirror lobes fit better here, contrary to Ngan et al. 2005's finding")
        out.append(f"{verdict} ({'; '.join(parts)}).")
    if gain:
        overall = next((g for g in gain if g["class"] == "all"), None)
        cls = [g for g in gain if g["class"] != "all"]
        if overall:
            txt = (f"A second GGX lobe (ggx2) lowers the error vs ggx by a median {_pct(1 - overall['median_ratio'])} "
                   f"overall and by more than 10% on {overall['helps']} of {overall['n']} materials")
            if cls:
                most = min(cls, key=lambda g: g["median_ratio"])
                least = max(cls, key=lambda g: g["median_ratio"])
                txt += (f"; it helps most for **{most['class']}** (median {_pct(1 - most['median_ratio'])}, "
                        f"up to {_pct(1 - most['min_ratio'])} on {most['min_material']}) and least for "
                        f"{least['class']} (median {_pct(1 - least['median_ratio'])})")
            worse = sum(g["worse"] for g in cls)
            if worse:
                txt += f"; on {worse} material(s) ggx2 ended above ggx (a missed optimum: ggx2 contains ggx)"
            out.append(txt + ".")
    if pubcmp:
        tot = sum(r["n"] for r in pubcmp)
        worse = sum(r["worse"] for r in pubcmp)
        worse_gb = sum(r["worse_gb"] for r in pubcmp)
        out.append(f"Against the published Ngan et al. 2005 parameters on the same data: ours is higher on {worse} "
                   f"of {tot} (material, model) pairs as published and on {worse_gb} with their G, B rescaled; "
                   "median ratio ours/published per model: "
                   + ", ".join(f"{r['model']} {r['ratio']:.3g} ({r['ratio_gb']:.3g} rescaled)" for r in pubcmp)
                   + ".")
    return out


def _bound_text(rec: dict) -> str:
    """The params a fit stopped at, with their values where the value is at one of that param's bounds."""
    from brdffit.models import get_model

    model = get_model(rec["model"])
    out = []
    for name in rec.get("at_bound") or []:
        v = rec["params"].get(name)
        if name == "psi" and "cxy" in rec["params"]:  # lafortune's fit coordinate: the direction of (cxy, cz)
            out.append(f"direction of (cxy, cz) = ({_fmt(rec['params']['cxy'], 3)}, {_fmt(rec['params']['cz'], 3)})")
            continue
        try:
            p = model.param(name)
        except KeyError:
            p = None
        if p is not None and isinstance(v, int | float) and any(
                abs(v - b) <= 1e-6 * max(1.0, abs(b)) for b in (p.lower, p.upper)):
            out.append(f"{name} = {_fmt(v, 3)}")
        else:
            out.append(name)
    return ", ".join(out) or "–"


def _document(table, specs, materials, summ, hm, gain, pubcmp, above, chosen, per_mat, figs, out, timing,
              with_pub, published_dir, render, render_size) -> Doc:
    d = Doc()
    rel = lambda p: Path(p).relative_to(out).as_posix()
    n = len(table.materials)
    d.h(1, "brdffit report: analytic BRDF models fitted to " + (
        "the synthetic bank" if all(m.kind == "synthetic" for m in materials) else "measured reflectance"))
    d.p(f"Generated {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')} by `brdffit report "
        + " ".join(specs) + (f" --published {published_dir}" if with_pub else "") + "`. "
        f"{n} materials × {len(table.models)} models; every number below is computed from `errors.csv` / "
        "`params.jsonl` in this folder.")

    d.h(2, "Conclusions")
    d.ul(_conclusions(table, summ, hm, gain, pubcmp))

    d.h(2, "Data, metric, machine")
    d.ul(_data_text(specs, materials))
    d.p("**Metric** (DESIGN.md §5), the Ngan et al. 2005 error on the standard measurement set:")
    d.code(METRIC_TEXT)
    dev = [abs(table.ngan[k] / table.fit_error[k] - 1.0) for k in table.records
           if np.isfinite(table.fit_error.get(k, np.nan)) and table.fit_error[k] > 0 and k in table.ngan]
    same = [x for x in dev if x < 1e-6]
    text = ("Every error in the tables, figures and `errors.csv` is recomputed here from the fit's params on the "
            "standard set. ")
    if len(same) == len(dev):
        text += (f"It agrees with the `error` of every params.jsonl line (the fitter's own value) to "
                 f"{max(dev, default=0.0):.1e} relative.")
    else:
        text += (f"For {len(same)} of {len(dev)} fits it agrees with the params.jsonl `error` to 1e-6; the other "
                 f"{len(dev) - len(same)} were polished on a subsampled set (see the fit config below), where "
                 f"params.jsonl holds the subset's value, up to {max(dev):.2%} away.")
    d.p(text)
    mach = _machine()
    cfg = timing["config"]
    d.ul([
        f"machine: {mach['platform']}; CPU {mach['cpu']}, {mach['cpu_count']} logical CPUs "
        f"({mach['usable_cpus']} usable); Python {mach['python']}; JAX {mach['jax']} on {mach['devices']}",
        f"wall time of this build: **{timing['wall']:.0f} s** — fitting {timing['fit']:.0f} s "
        f"({timing['new_fits']} new fits" + (f", {timing['seeded']} taken from --results" if timing["seeded"] else "")
        + f"), standard-set scoring {timing['eval']:.0f} s, figures {timing['figures']:.0f} s, "
        f"renders {timing['render']:.0f} s; CPU time of the process {timing['cpu']:.0f} s; load average "
        f"{timing['load']:.1f} at the start"
        + (" (above the CPU count: other jobs shared the machine)" if timing["load"] > (mach["usable_cpus"] or 1)
           else ""),
        "fit config: " + _config_text(cfg)
        + "".join(f"; {m}: {_config_text(c)}" for m, c in timing["model_configs"].items() if m in table.models)
        + ("" if timing["new_fits"] else " (no new fits in this build: every fit was read from params.jsonl, "
           "written by an earlier build of this report)"),
        "sum of per-fit seconds recorded in params.jsonl: "
        f"{sum(_f(r.get('seconds')) for r in table.records.values()):.0f} s (compilation included)",
    ])

    d.h(2, "Summary per model")
    d.p("Ngan error over all materials; *best* counts the materials where the model has the lowest error of all "
        f"models (ties to the first), *best 1-lobe* the same among the one-lobe models (all but "
        f"{', '.join(sorted(TWO_LOBE))}).")
    rows = []
    for r in sorted(summ, key=rank_key):
        rows.append([r["model"], r["n"], _fmt(r["median"]), _fmt(r["mean"]), _fmt(r["p90"]), r["best"],
                     "–" if r["best_one_lobe"] is None else r["best_one_lobe"], _fmt(r["median_e2"]),
                     f"{r['converged']}/{r['n']}", r["at_bound"], _fmt(r["median_seconds"], 3)])
    d.table(["model", "n", "median", "mean", "90th pct", "best", "best 1-lobe", "median E2", "converged",
             "at bound", "median s/fit"], rows)
    best = min(summ, key=rank_key)["model"]
    d.img(rel(figs["sorted"]), f"Ngan error per material, sorted by the best model ({best}); log scale, one curve "
          "per model.")

    cm = class_medians(table)
    d.h(3, "Median error per material class")
    d.table(["class", "n"] + table.models + ["best"],
            [[c, k] + [_fmt(med[m], 3) for m in table.models] + [min(med, key=lambda m: med[m]
                                                                    if np.isfinite(med[m]) else np.inf)]
             for c, k, med in cm], ["l", "r"] + ["r"] * len(table.models) + ["l"])

    d.h(2, "Half-vector vs mirror lobes")
    d.p("Ngan et al. 2005 found that lobes around the half vector (Blinn–Phong, Ward, Cook–Torrance) fit measured "
        "materials better than lobes around the mirror direction (Phong, Lafortune). Ratio = half-vector error / "
        "mirror error per material; *wins* = materials where the half-vector model is lower.")
    if hm:
        d.table(["half-vector", "mirror", "n", "wins", "median ratio", "geometric-mean ratio", "median E half",
                 "median E mirror"],
                [[r["half"], r["mirror"], r["n"], r["wins"], _fmt(r["median_ratio"]), _fmt(r["geomean_ratio"]),
                  _fmt(r["median_half"]), _fmt(r["median_mirror"])] for r in hm], ["l", "l"] + ["r"] * 6)
    else:
        d.p("(No pairing of " + "; ".join(f"{a} / {b}" for a, b in HALF_MIRROR) + " has both models in this report.)")
    if figs.get("half"):
        d.img(rel(figs["half"]), "Half-vector vs mirror lobe error per material (below the diagonal: half-vector "
              "lower).")

    d.h(2, "Two GGX lobes (ggx2) vs one (ggx)")
    if gain:
        d.p("`ggx2` = kd/π + two GGX lobes sharing F0, each with its own roughness and RGB scale; it contains "
            "`ggx`, so its error can only be lower at the optimum. Ratio = E(ggx2) / E(ggx).")
        d.table(["class", "n", "median ratio", "median gain", "largest gain", "on", "gain > 10%", "ggx2 > ggx"],
                [[g["class"], g["n"], _fmt(g["median_ratio"]), _pct(1 - g["median_ratio"]), _pct(1 - g["min_ratio"]),
                  g["min_material"], g["helps"], g["worse"]] for g in gain], ["l"] + ["r"] * 4 + ["l", "r", "r"])
        if figs.get("two"):
            d.img(rel(figs["two"]), "E(ggx2)/E(ggx) per material, by class (bar: median).")
    else:
        d.p("(ggx and ggx2 are not both in this report.)")

    if with_pub:
        _published_section(d, table, pubcmp, above, figs, rel)

    d.h(2, "Fits that did not converge or stopped at a bound")
    bad = [r for k, r in sorted(table.records.items()) if not r.get("converged") or r.get("at_bound")
           or "nan" in (r.get("notes") or [])]
    if bad:
        d.p(f"{len(bad)} of {len(table.records)} fits. A bound is often the true optimum (e.g. F0 = 1 for a metal, "
            "a lobe switched off for a diffuse material); non-convergence means the LM hit its step limit.")
        d.table(["material", "model", "Ngan error", "converged", "at bound", "iterations", "notes"],
                [[r["material"], r["model"], _fmt(_f(r.get("error"))), "yes" if r.get("converged") else "**no**",
                  _bound_text(r),
                  r.get("iterations"),
                  "; ".join(n for n in r.get("notes") or [] if not n.startswith("at bound")) or "–"] for r in bad],
                ["l", "l", "r", "l", "l", "r", "l"])
    else:
        d.p("None: every fit converged strictly inside its bounds.")

    d.h(2, "Selected materials: slices, lobes" + (", renders" if render else ""))
    d.p("One material per class (" + ", ".join(FIGURE_CLASSES) + "); the best fits by Ngan error are drawn.")
    for name, why in chosen:
        info = per_mat[name]
        d.h(3, f"{name} ({table.classes[name]})")
        fits = info["fits"]
        line = f"Chosen as {why}. Best fits: " + ", ".join(f"{r['model']} {_fmt(_f(r['error']))}" for r in fits)
        if info.get("delta_e"):
            line += "; mean ΔE2000 of the renders: " + ", ".join(
                f"{r['model']} {de:.2f}" for r, de in zip(fits, info["delta_e"], strict=True))
        d.p(line + ".")
        d.img(rel(info["slice"]), f"{name}: θh × θd slice at φd = 90°, data | {fits[0]['model']} | difference.")
        d.img(rel(info["lobes"]), f"{name}: incidence-plane lobes (θi = 30°, 60°; "
              f"{'log' if info['lobes_log'] else 'linear'} scale), data and the best {len(fits)} fits.")
        if info.get("spheres"):
            d.img(rel(info["spheres"]), f"{name}: spheres under the sun preset, {render_size[0]} px, "
                  f"{render_size[1]} spp — measured reference and the best fits, ΔE2000 maps below.")

    d.h(2, "All errors")
    d.p("Ngan error per material (rows, by class) and model; the lowest of each row in bold. Löw E2 columns are in "
        "`errors.csv`.")
    order = sorted(table.materials, key=lambda m: (CLASSES.index(table.classes[m]), m))
    rows = []
    for m in order:
        b = table.best_model(m)
        rows.append([m, table.classes[m]] + [(f"**{_fmt(table.ngan.get((m, k)), 3)}**" if k == b
                                               else _fmt(table.ngan.get((m, k)), 3)) for k in table.models])
    d.table(["material", "class"] + table.models, rows, ["l", "l"] + ["r"] * len(table.models))
    d.p("Files: `errors.csv` (Ngan and E2 per material × model"
        + (", published columns" if with_pub else "") + "), `summary.csv`, `params.jsonl` (the fits), `figures/`.")
    return d


def _published_section(d: Doc, table: Table, pubcmp, above, figs, rel):
    d.h(2, "Published fits (Ngan et al. 2005) on the same data")
    d.p("The published parameters of the seven Ngan models are evaluated with our implementation of each model on "
        "the standard set against the same data and scored with the same metric; our fits' errors in this section "
        "are recomputed on the standard set too (they equal the params.jsonl errors unless a fit was made on a "
        "subsampled set). Ours/published < 1 means our fit is better on this data.")
    scales = np.array([s for s in table.channel_scale.values() if all(np.isfinite(s)) and s[0] > 0])
    note = ("**Channel scale.** A teammate found that the published fits' G and B channels look about 1.15× and "
            "1.66× low against the NBRDF data — MERL's per-channel scale factors (DESIGN §6); the published fits "
            "seem to have been made on data without them. So the published error is shown both as given and with "
            "the published model's G, B output multiplied by (1.15, 1.66), and the comparison is fair both ways.")
    if scales.size:
        rel_s = scales / scales[:, :1]
        note += (f" Check from this data: the least-squares per-channel scale that best matches each published fit "
                 f"to the data has median G/R = {np.median(rel_s[:, 1]):.3g} and B/R = {np.median(rel_s[:, 2]):.3g} "
                 f"over {len(scales)} published fits.")
    d.p(note)
    d.table(["model", "n", "median ours", "median published", "median published G,B rescaled", "ours/published",
             "ours/published rescaled", "ours > published", "ours > rescaled"],
            [[r["model"], r["n"], _fmt(r["median_ours"]), _fmt(r["median_published"]),
              _fmt(r["median_published_gb"]), _fmt(r["ratio"], 3), _fmt(r["ratio_gb"], 3), r["worse"],
              r["worse_gb"]] for r in pubcmp])
    if figs.get("pub"):
        d.img(rel(figs["pub"]), "Our error vs the published params' error per material (grey: as published; blue: "
              "G, B rescaled).")
    d.h(3, "Where ours is higher than published")
    if above:
        d.p(f"{len(above)} (material, model) pair(s) where our error exceeds the published params' (as given or "
            "rescaled, whichever is lower); the explanation is derived from the two parameter sets.")
        d.table(["material", "model", "ours", "published", "published rescaled", "ours above by", "explanation"],
                [[r["material"], r["model"], _fmt(r["ours"]), _fmt(r["published"]), _fmt(r["published_gb"]),
                  _pct(r["excess"]), r["why"]] for r in above], ["l", "l", "r", "r", "r", "r", "l"])
    else:
        d.p("None: on every material with published params our fit is at least as good, as given and rescaled.")
    missing = sorted({m for m in table.materials} - {k[0] for k in table.published})
    if missing:
        d.p(f"No published fits for {len(missing)} material(s): {', '.join(missing)}.")


# ---------------------------------------------------------------------------------------------------------
# CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", nargs="*", metavar="DATA",
                        help="MERL .binary, NBRDF .h5, a directory of those, or synthetic:NAME / synthetic:all "
                             "(default: synthetic:all)")
    parser.add_argument("--published", metavar="DIR",
                        help="folder of published .fit files (Ngan et al. 2005): compare their params' errors")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"output folder (default: {DEFAULT_OUT} without DATA, else ./report)")
    parser.add_argument("--results", metavar="FILE",
                        help="results.jsonl of an earlier `brdffit fit`: its fits are copied into <out>/params.jsonl "
                             "(FILE is only read); missing pairs are fitted")
    parser.add_argument("--models", nargs="+", metavar="NAME", default=None,
                        help="models to fit and compare (default: the 11 of DESIGN §4 and ggx2)")
    parser.add_argument("--show", nargs="+", metavar="MATERIAL", default=None,
                        help="materials for the slice/lobe/render figures (default: one typical per class)")
    parser.add_argument("--no-render", action="store_true", help="skip the sphere renders")
    parser.add_argument("--quick", action="store_true",
                        help="fit and score on subsampled sets (stride (2, 2, 4)), smaller renders")


def run(args) -> int:
    models = None
    if args.models:
        models = []
        for name in args.models:
            models.extend(default_models() if name == "default" else [name])
    out = args.out or (DEFAULT_OUT if not args.data else "report")
    res = build_report(args.data or None, out, models=models, published=args.published, results=args.results,
                       render=not args.no_render, quick=args.quick, show=args.show)
    best = min(res["summary"], key=lambda r: r["median"])
    print(f"wrote {res['index_md']} and {res['index_html']} ({len(res['figures'])} figures, "
          f"{len(res['table'].materials)} materials × {len(res['table'].models)} models; best by median: "
          f"{best['model']} {best['median']:.4g}) in {res['wall_seconds']:.0f} s")
    return 0
