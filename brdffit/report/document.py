"""The report document: its sections, in order, built from one `ReportContent` (the table, the statistics
computed from it, the figures and how the build ran) into a `markup.Doc`."""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdffit.models import get_model
from brdffit.report import prose
from brdffit.report.classes import CLASSES, FIGURE_CLASSES
from brdffit.report.markup import Doc
from brdffit.report.numbers import as_float, fmt, pct
from brdffit.report.table import (
    ANISOTROPIC_SET,
    Table,
    class_medians,
    half_mirror_pairs,
    rank_key,
    record_config,
    two_lobe_models,
)

SHOWN = "given with --show"  # why a material named by --show is drawn (`build._choose`)


@dataclass(frozen=True)
class ReportContent:
    """Everything the document shows. The statistics are those of `brdffit.report.table` computed from `table`;
    the figure paths lie under `out`."""

    table: Table
    specs: list[str]  # DATA as given to the report
    materials: list  # the brdffit.data.sources.Material of each table row
    summary: list[dict]  # table.summary(table)
    half_mirror: list[dict]  # table.half_vs_mirror(table)
    two_lobe: list[dict]  # table.two_lobe_gain(table, *two_lobe_pair)
    two_lobe_pair: tuple[str, str] | None  # (one-lobe, two-lobe) models compared, table.two_lobe_pair
    published: list[dict]  # table.published_comparison(table); [] without published fits
    above_published: list[dict]  # table.ours_above_published(table); [] without published fits
    shown: list[tuple[str, str]]  # (material, why it was chosen) for the per-material figures
    per_material: dict  # material -> {"fits", "slice", "lobes", "lobes_log"[, "spheres", "delta_e"]}
    figures: dict  # "sorted", "half", "two"[, "pub"] -> PNG path, or None where the figure has no data
    out: Path  # the report folder
    timing: dict  # seconds per stage ("fit", "eval", "figures", "render", "wall", "cpu"), "load", "new_fits",
    #               "seeded", "config" and "model_configs" (the FitConfigs of the fits)
    machine: dict  # platform, cpu, cpu_count, usable_cpus, python, jax, devices
    later: list = ()  # table.later_comparison(table): the published fits after Ngan; () without them
    later_above: list = ()  # table.later_above(table)
    # published sets of the report's materials whose model is not among the report's models:
    # [(source label, model, number of materials)] (build._published_for)
    not_compared: list = ()
    anisotropic: list = ()  # table.anisotropic_gain(table): best anisotropic vs isotropic per anisotropic target
    siblings: list = ()  # table.sibling_ratios(table): anisotropic models vs their isotropic siblings
    published_dir: object = None  # the folder of published .fit files, None without one
    render_size: tuple | None = None  # (pixels, spp or None: converged) of the sphere renders; None: not rendered

    @property
    def with_published(self) -> bool:
        return bool(self.published_dir)

    def rel(self, path) -> str:
        """A figure's path relative to the report folder (as the documents link it)."""
        return Path(path).relative_to(self.out).as_posix()


def document(c: ReportContent) -> Doc:
    """The whole report, section by section."""
    d = Doc()
    _header(d, c)
    d.h(2, "Conclusions")
    d.ul(prose.conclusions(c.table, c.summary, c.half_mirror, c.two_lobe, c.published, c.two_lobe_pair, c.later)
         + prose.anisotropic_conclusions(c.anisotropic, c.siblings))
    _data_section(d, c)
    _summary_section(d, c)
    if c.anisotropic or c.siblings:
        _anisotropic_section(d, c)
    _half_mirror_section(d, c)
    _two_lobe_section(d, c)
    if c.with_published:
        _published_section(d, c)
    if c.later or _later_not_compared(c):
        _later_section(d, c)
    _bad_fits_section(d, c)
    _materials_section(d, c)
    _all_errors_section(d, c)
    return d


def _header(d: Doc, c: ReportContent) -> None:
    table = c.table
    d.h(1, "brdffit report: analytic BRDF models fitted to " + (
        "the synthetic bank" if all(m.kind == "synthetic" for m in c.materials) else "measured reflectance"))
    d.p(f"Generated {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')} by `brdffit report "
        + " ".join(c.specs) + (f" --published {c.published_dir}" if c.with_published else "") + "`. "
        f"{len(table.materials)} materials × {len(table.models)} models; every number below is computed from "
        "`errors.csv` / `params.jsonl` in this folder.")


def _data_section(d: Doc, c: ReportContent) -> None:
    table, timing, mach = c.table, c.timing, c.machine
    d.h(2, "Data, metric, machine")
    d.ul(prose.data_text(c.specs, c.materials))
    d.p("**Metric** (docs/metric.md), the Ngan et al. 2005 error on the standard measurement set:")
    d.code(prose.METRIC_TEXT)
    d.p(prose.recomputation_text(table))
    sets = prose.scoring_sets_text(table)
    if sets:
        d.p(sets)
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
           else "")
        + (f"; {timing['cache_hits']} compiled programs were loaded from the compilation cache instead of compiled "
           "(docs/cli.md, \"Compilation cache\"; a cold build takes longer)" if timing.get("cache_hits") else "")
        + _cached_text(timing.get("cached", (0, 0))),
        "fit config: " + prose.config_text(cfg, four_d=bool(_four_d_pairs(table)))
        + "".join(f"; {m} (on the isotropic sets): {prose.config_text(k)}" for m, k in timing["model_configs"].items()
                  if m in table.models)
        + ("" if timing["new_fits"] else " (no new fits in this build: every fit was read from params.jsonl, "
           "written by an earlier build of this report)"),
        "sum of per-fit seconds recorded in params.jsonl: "
        f"{sum(as_float(r.get('seconds')) for r in table.records.values()):.0f} s (compilation included)",
    ])


def _cached_text(cached) -> str:
    """The timing line's note of the scores and renders read from `<out>/.cache` (`brdffit.report.cache`)."""
    n_scores, n_renders = cached
    if not n_scores and not n_renders:
        return ""
    return (f"; {n_scores} standard-set scores and {n_renders} sphere renders were read from .cache/, made by an "
            "earlier build with the same inputs and code (docs/cli.md, \"brdffit report\"; a cold build takes "
            "longer)")


def _four_d_pairs(table: Table) -> list:
    """The (material, model) fits made on the 4-D sets (their records' FitConfig says `anisotropic`)."""
    return [k for k, r in table.records.items() if record_config(r).get("anisotropic")]


def _summary_section(d: Doc, c: ReportContent) -> None:
    table, summ = c.table, c.summary
    d.h(2, "Summary per model")
    d.p("Ngan error over all materials; *best* counts the materials where the model has the lowest error of all "
        f"models (ties to the first), *best 1-lobe* the same among the one-lobe models (all but "
        f"{', '.join(sorted(two_lobe_models()))}).")
    rows = []
    for r in sorted(summ, key=rank_key):
        rows.append([r["model"], r["n"], fmt(r["median"]), fmt(r["mean"]), fmt(r["p90"]), r["best"],
                     "–" if r["best_one_lobe"] is None else r["best_one_lobe"], fmt(r["median_e2"]),
                     f"{r['converged']}/{r['n']}", r["at_bound"], fmt(r["median_seconds"], 3)])
    d.table(["model", "n", "median", "mean", "90th pct", "best", "best 1-lobe", "median E2", "converged",
             "at bound", "median s/fit"], rows)
    best = min(summ, key=rank_key)["model"]
    d.img(c.rel(c.figures["sorted"]), f"Ngan error per material, sorted by the best model ({best}); log scale, one "
          "curve per model.")

    cm = class_medians(table)
    d.h(3, "Median error per material class")
    d.table(["class", "n"] + table.models + ["best"],
            [[cls, k] + [fmt(med[m], 3) for m in table.models] + [min(med, key=lambda m: med[m]
                                                                     if np.isfinite(med[m]) else np.inf)]
             for cls, k, med in cm], ["l", "r"] + ["r"] * len(table.models) + ["l"])


def _anisotropic_section(d: Doc, c: ReportContent) -> None:
    d.h(2, "Anisotropic models and targets")
    if c.anisotropic:
        d.p("Per anisotropic target (scored on the 4-D standard set, like every fit to it): the best anisotropic "
            "model against the best isotropic one; ratio = E(best isotropic) / E(best anisotropic), what the "
            "second roughness buys.")
        d.table(["material", "class", "best anisotropic", "error", "best isotropic", "error", "ratio"],
                [[r["material"], r["class"], r["aniso"], fmt(r["error_aniso"]), r["iso"], fmt(r["error_iso"]),
                  f"{r['ratio']:.3g}×"] for r in c.anisotropic], ["l", "l", "l", "r", "l", "r", "r"])
    if c.siblings:
        d.p("On the isotropic materials (scored on the isotropic standard set) an anisotropic model can do no "
            "better than its isotropic sibling at the optimum and should come out isotropic, with the "
            "sibling's error: ratio = E(anisotropic) / E(sibling).")
        d.table(["anisotropic", "isotropic sibling", "n", "median ratio", "lowest", "highest"],
                [[r["model"], r["sibling"], r["n"], fmt(r["median_ratio"], 5), fmt(r["min_ratio"], 5),
                  fmt(r["max_ratio"], 5)] for r in c.siblings], ["l", "l", "r", "r", "r", "r"])


def _half_mirror_section(d: Doc, c: ReportContent) -> None:
    hm = c.half_mirror
    d.h(2, "Half-vector vs mirror lobes")
    d.p("Ngan et al. 2005 found that lobes around the half vector (Blinn–Phong, Ward, Cook–Torrance) fit measured "
        "materials better than lobes around the mirror direction (Phong, Lafortune). Ratio = half-vector error / "
        "mirror error per material; *wins* = materials where the half-vector model is lower.")
    if hm:
        d.table(["half-vector", "mirror", "n", "wins", "median ratio", "geometric-mean ratio", "median E half",
                 "median E mirror"],
                [[r["half"], r["mirror"], r["n"], r["wins"], fmt(r["median_ratio"]), fmt(r["geomean_ratio"]),
                  fmt(r["median_half"]), fmt(r["median_mirror"])] for r in hm], ["l", "l"] + ["r"] * 6)
    else:
        pairs = "; ".join(f"{a} / {b}" for a, b in half_mirror_pairs())
        d.p(f"(No pairing of {pairs} has both models in this report.)")
    if c.figures.get("half"):
        d.img(c.rel(c.figures["half"]), "Half-vector vs mirror lobe error per material (below the diagonal: "
              "half-vector lower).")


def _two_lobe_section(d: Doc, c: ReportContent) -> None:
    gain, pair = c.two_lobe, c.two_lobe_pair
    d.h(2, f"Two lobes ({pair[1]}) vs one ({pair[0]})" if pair else "Two lobes vs one")
    if gain:
        one, two = pair
        d.p(f"`{two}` = {get_model(two).summary} It contains `{one}`, so its error can only be lower at the "
            f"optimum. Ratio = E({two}) / E({one}).")
        d.table(["class", "n", "median ratio", "median gain", "largest gain", "on", "gain > 10%", f"{two} > {one}"],
                [[g["class"], g["n"], fmt(g["median_ratio"]), pct(1 - g["median_ratio"]), pct(1 - g["min_ratio"]),
                  g["min_material"], g["helps"], g["worse"]] for g in gain], ["l"] + ["r"] * 4 + ["l", "r", "r"])
        if c.figures.get("two"):
            d.img(c.rel(c.figures["two"]), f"E({two})/E({one}) per material, by class (bar: median).")
    else:
        d.p("(No one-lobe model is in this report together with its two-lobe extension.)")


def _published_section(d: Doc, c: ReportContent) -> None:
    table, above = c.table, c.above_published
    d.h(2, "Published fits (Ngan et al. 2005) on the same data")
    d.p("The published parameters of the seven Ngan models are evaluated with our implementation of each model on "
        "the standard set against the same data and scored with the same metric; our fits' errors in this section "
        "are recomputed on the standard set too (they equal the params.jsonl errors unless a fit was made on a "
        "subsampled set). Ours/published < 1 means our fit is better on this data.")
    d.p(prose.channel_scale_text(table))
    d.table(["model", "n", "median ours", "median published", "median published G,B rescaled", "ours/published",
             "ours/published rescaled", "ours > published", "ours > rescaled"],
            [[r["model"], r["n"], fmt(r["median_ours"]), fmt(r["median_published"]),
              fmt(r["median_published_gb"]), fmt(r["ratio"], 3), fmt(r["ratio_gb"], 3), r["worse"],
              r["worse_gb"]] for r in c.published])
    ngan_missing = [x for x in c.not_compared if x[0] == "Ngan et al. 2005"]
    if ngan_missing:
        d.p(_not_compared_text(ngan_missing))
    if c.figures.get("pub"):
        d.img(c.rel(c.figures["pub"]), "Our error vs the published params' error per material (grey: as published; "
              "blue: G, B rescaled).")
    d.h(3, "Where ours is higher than published")
    if above:
        d.p(f"{len(above)} (material, model) pair(s) where our error exceeds the published params' (as given or "
            "rescaled, whichever is lower); the explanation is derived from the two parameter sets.")
        d.table(["material", "model", "ours", "published", "published rescaled", "ours above by", "explanation"],
                [[r["material"], r["model"], fmt(r["ours"]), fmt(r["published"]), fmt(r["published_gb"]),
                  pct(r["excess"]), r["why"]] for r in above], ["l", "l", "r", "r", "r", "r", "l"])
    else:
        d.p("None: on every material with published params our fit is at least as good, as given and rescaled.")
    missing = sorted({m for m in table.materials} - {k[0] for k in table.published})
    if missing:
        d.p(f"No published fits for {len(missing)} material(s): {', '.join(missing)}.")


METRIC_NAMES = {"ngan": "Ngan error (Löw E1)", "low-e2": "Löw E2"}


def _later_sources(c: ReportContent) -> str:
    """The published sets after Ngan the report compares, by their labels without the metric ('Löw et al. 2012
    and Bagher et al. 2012'), as found in the comparison."""
    names = list(dict.fromkeys(r["source"].removesuffix(" E1").removesuffix(" E2") for r in c.later))
    return " and ".join(names) if names else "none compared"


def _not_compared_text(items) -> str:
    """One sentence naming each published set (source label, model, materials) the report does not compare."""
    return ("Not compared, because their model is not among this report's models (--model): "
            + "; ".join(f"{label} ({model}, {n} material(s))" for label, model, n in items) + ".")


def _later_not_compared(c: ReportContent) -> list:
    return [x for x in c.not_compared if x[0] != "Ngan et al. 2005"]


def _later_section(d: Doc, c: ReportContent) -> None:
    if not c.later:  # every published set after Ngan left out with its model
        d.h(2, "Published fits after Ngan")
        d.p(_not_compared_text(_later_not_compared(c)))
        return
    d.h(2, f"Published fits after Ngan: {_later_sources(c)}")
    d.p("Löw et al. 2012 published per-material fits of four models, each fitted once with their E1 (the "
        "cosine-weighted L2 of Ngan et al., our Ngan error) and/or once with their E2 (the cosine-weighted log "
        "error); Bagher et al. 2012 published SGD fits without stating the error they minimised. Each published "
        "fit is scored on the same data with the metric it was fitted with, against our fit of the same model "
        "made with that metric as its objective: our Ngan-error fit (params.jsonl) for E1, our E2-objective fit "
        "(params-e2.jsonl) for E2. Bagher's fits are scored both ways. Ours/published < 1 means our fit is better.")
    d.table(["published set", "model", "scored with", "n", "median ours", "median published", "ours/published",
             "ours > published"],
            [[r["source"], r["model"], METRIC_NAMES[r["metric"]], r["n"], fmt(r["median_ours"]),
              fmt(r["median_published"]), fmt(r["ratio"], 3), r["worse"]] for r in c.later],
            ["l", "l", "l"] + ["r"] * 5)
    if _later_not_compared(c):
        d.p(_not_compared_text(_later_not_compared(c)))
    if c.figures.get("later"):
        d.img(c.rel(c.figures["later"]), "Our error vs the published params' error per material, per published set "
              "and metric; below the diagonal: ours lower.")
    d.h(3, "Where ours is higher than a published fit after Ngan")
    above = c.later_above
    if above:
        d.p(f"{len(above)} (material, published set, metric) case(s); the explanation is derived from the two "
            "parameter sets.")
        d.table(["material", "published set", "model", "scored with", "ours", "published", "ours above by",
                 "explanation"],
                [[r["material"], r["source"], r["model"], METRIC_NAMES[r["metric"]], fmt(r["ours"]),
                  fmt(r["published"]), pct(r["excess"]), r["why"]] for r in above],
                ["l", "l", "l", "l", "r", "r", "r", "l"])
    else:
        d.p("None: on every material, published set and metric our fit is at least as good.")


def _bad_fits_section(d: Doc, c: ReportContent) -> None:
    table = c.table
    d.h(2, "Fits that did not converge or stopped at a bound")
    bad = [r for k, r in sorted(table.records.items()) if not r.get("converged") or r.get("at_bound")
           or "nan" in (r.get("notes") or [])]
    if bad:
        d.p(f"{len(bad)} of {len(table.records)} fits. A bound is often the true optimum (e.g. F0 = 1 for a metal, "
            "a lobe switched off for a diffuse material); non-convergence means the LM hit its step limit.")
        d.table(["material", "model", "Ngan error", "converged", "at bound", "iterations", "notes"],
                [[r["material"], r["model"], fmt(as_float(r.get("error"))), "yes" if r.get("converged") else "**no**",
                  _bound_text(r),
                  r.get("iterations"),
                  "; ".join(n for n in r.get("notes") or [] if not n.startswith("at bound")) or "–"] for r in bad],
                ["l", "l", "r", "l", "l", "r", "l"])
    else:
        d.p("None: every fit converged strictly inside its bounds.")


def _bound_text(rec: dict) -> str:
    """The params a fit stopped at, with their values where the value is at one of that param's bounds."""
    from brdffit.models import get_model

    model = get_model(rec["model"])
    out = []
    for name in rec.get("at_bound") or []:
        v = rec["params"].get(name)
        try:
            p = model.param(name)
        except KeyError:
            p = None
        if p is not None and isinstance(v, int | float) and any(
                abs(v - b) <= 1e-6 * max(1.0, abs(b)) for b in (p.lower, p.upper)):
            out.append(f"{name} = {fmt(v, 3)}")
        else:
            out.append(name)
    return ", ".join(out) or "–"


def _materials_section(d: Doc, c: ReportContent) -> None:
    table = c.table
    d.h(2, "Selected materials: slices, lobes" + (", renders" if c.render_size else ""))
    if c.shown and all(why == SHOWN for _, why in c.shown):
        d.p("The materials given with --show; the best fits by Ngan error are drawn.")
    else:
        d.p("One material per class (" + ", ".join(FIGURE_CLASSES) + "); the best fits by Ngan error are drawn.")
    for name, why in c.shown:
        info = c.per_material[name]
        d.h(3, f"{name} ({table.classes[name]})")
        fits = info["fits"]
        line = ("Given with --show." if why == SHOWN else f"Chosen as {why}.") + " Best fits: "
        line += ", ".join(f"{r['model']} {fmt(as_float(r['error']))}" for r in fits)
        if info.get("delta_e"):
            line += "; mean ΔE2000 of the renders: " + ", ".join(
                f"{r['model']} {de:.2f}" for r, de in zip(fits, info["delta_e"], strict=True))
        d.p(line + ".")
        d.img(c.rel(info["slice"]), f"{name}: θh × θd slice at φd = 90°, data | {fits[0]['model']} | difference.")
        if info.get("phi_slice"):
            d.img(c.rel(info["phi_slice"]), f"{name}: θh × φh slice at θd = 10°, φd = 90° (φh = 0 along the "
                  f"tangent), data | {fits[0]['model']} | difference: an isotropic BRDF is constant along φh.")
        planes = " in the planes along (φ = 0°) and across (φ = 90°) the tangent" if info.get("phi_slice") else ""
        d.img(c.rel(info["lobes"]), f"{name}: incidence-plane lobes{planes} (θi = 30°, 60°; "
              f"{'log' if info['lobes_log'] else 'linear'} scale), data and the best {len(fits)} fits.")
        if info.get("spheres"):
            spp = c.render_size[1]
            d.img(c.rel(info["spheres"]), f"{name}: spheres under the studio preset (map and key light), "
                  f"{c.render_size[0]} px, " + (f"{spp} spp" if spp else "converged") +
                  " — measured reference and the best fits, ΔE2000 maps below (0–8: ≈1 is just noticeable).")


def _all_errors_section(d: Doc, c: ReportContent) -> None:
    table = c.table
    d.h(2, "All errors")
    d.p("Ngan error per material (rows, by class) and model; the lowest of each row in bold. Löw E2 columns are in "
        "`errors.csv`.")
    order = sorted(table.materials, key=lambda m: (CLASSES.index(table.classes[m]), m))
    with_set = len(set(table.scoring_set.values())) > 1 or ANISOTROPIC_SET in table.scoring_set.values()
    rows = []
    for m in order:
        b = table.best_model(m)
        rows.append([m, table.classes[m]] + ([table.scoring_set[m]] if with_set else [])
                    + [(f"**{fmt(table.ngan.get((m, k)), 3)}**" if k == b else fmt(table.ngan.get((m, k)), 3))
                       for k in table.models])
    d.table(["material", "class"] + (["set"] if with_set else []) + table.models, rows,
            ["l", "l"] + (["l"] if with_set else []) + ["r"] * len(table.models))
    d.p("Files: `errors.csv` (Ngan and E2 per material × model"
        + (", published columns" if c.with_published else "") + "), `summary.csv`, `params.jsonl` (the fits), "
        "`figures/`.")
