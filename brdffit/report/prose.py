"""The report's sentences that are computed from the tables: the data description, the metric, the conclusions,
how the recomputed errors agree with the fitter's, the channel-scale check of the published fits, and the fit
config. Nothing here is a hand-written number."""

from __future__ import annotations

import math

import numpy as np

from brdffit.report.numbers import fmt, pct
from brdffit.report.table import rank_key, two_lobe_models


def data_text(specs, materials) -> list[str]:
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


def conclusions(table, summ, hm, gain, pubcmp, pair=None, latercmp=()) -> list[str]:
    out = []
    by = sorted(summ, key=rank_key)
    first, second = by[0], by[1] if len(by) > 1 else None
    n = len(table.materials)
    txt = f"**{first['model']}** ranks first by median Ngan error ({fmt(first['median'])}"
    if second:
        lower = 1.0 - first["median"] / second["median"] if second["median"] > 0 else math.nan
        a, b = table.column(first["model"]), table.column(second["model"])
        ok = np.isfinite(a) & np.isfinite(b)
        wins = int(np.sum(a[ok] < b[ok]))
        txt += (f"), {pct(lower)} below the runner-up **{second['model']}** ({fmt(second['median'])}); "
                f"it is lower than {second['model']} on {wins} of {int(ok.sum())} materials and the best of all "
                f"{len(summ)} models on {first['best']} of {n}.")
    out.append(txt)
    single = [r for r in by if r["model"] not in two_lobe_models()]
    if single and single[0]["model"] != first["model"]:
        s = single[0]
        out.append(f"The best one-lobe model is **{s['model']}** (median {fmt(s['median'])}, best one-lobe model "
                   f"on {s['best_one_lobe']} of {n} materials).")
    out.append("Ranking by median error: " + " < ".join(f"{r['model']} ({fmt(r['median'], 3)})" for r in by) + ".")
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
            one, two = pair
            txt = (f"A second lobe ({two}) lowers the error vs {one} by a median {pct(1 - overall['median_ratio'])} "
                   f"overall and by more than 10% on {overall['helps']} of {overall['n']} materials")
            if cls:
                most = min(cls, key=lambda g: g["median_ratio"])
                least = max(cls, key=lambda g: g["median_ratio"])
                txt += (f"; it helps most for **{most['class']}** (median {pct(1 - most['median_ratio'])}, "
                        f"up to {pct(1 - most['min_ratio'])} on {most['min_material']}) and least for "
                        f"{least['class']} (median {pct(1 - least['median_ratio'])})")
            worse = sum(g["worse"] for g in cls)
            if worse:
                txt += f"; on {worse} material(s) {two} ended above {one} (a missed optimum: {two} contains {one})"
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
    if latercmp:
        tot = sum(r["n"] for r in latercmp)
        worse = sum(r["worse"] for r in latercmp)
        parts = [f"{r['source'].replace(' et al.', '')} {r['model']}"
                 + ("" if r["fitted"] else f" ({'E1' if r['metric'] == 'ngan' else 'E2'})") + f" {r['ratio']:.3g}"
                 for r in latercmp]
        sets = ", ".join(dict.fromkeys(r["source"] for r in latercmp))
        out.append(f"Against the published fits after Ngan ({sets}), each scored "
                   f"with the metric it was fitted with and against our fit made with that metric: ours is higher on "
                   f"{worse} of {tot} (material, model, metric) cases; median ratio ours/published: "
                   + ", ".join(parts) + ".")
    return out


def recomputation_text(table) -> str:
    """How the standard-set errors of the tables compare with the `error` of each params.jsonl line."""
    from brdffit.report.table import ISOTROPIC_SET, record_config

    def other_set(k):  # fitted on the 4-D sets, scored on the isotropic one (an anisotropic model, isotropic data)
        four_d = bool(record_config(table.records[k]).get("anisotropic"))
        return four_d and table.scoring_set.get(k[0], ISOTROPIC_SET) == ISOTROPIC_SET

    keys = [k for k in table.records
            if np.isfinite(table.fit_error.get(k, np.nan)) and table.fit_error[k] > 0 and k in table.ngan]
    dev = {k: abs(table.ngan[k] / table.fit_error[k] - 1.0) for k in keys}
    same = [k for k in keys if dev[k] < 1e-6]
    moved = [k for k in keys if dev[k] >= 1e-6 and other_set(k)]
    subset = [k for k in keys if dev[k] >= 1e-6 and not other_set(k)]
    text = ("Every error in the tables, figures and `errors.csv` is recomputed here from the fit's params on the "
            "material's standard set. ")
    if not moved and not subset:
        text += (f"It agrees with the `error` of every params.jsonl line (the fitter's own value) to "
                 f"{max(dev.values(), default=0.0):.1e} relative.")
        return text
    text += f"For {len(same)} of {len(keys)} fits it agrees with the params.jsonl `error` to 1e-6"
    parts = []  # (count, what they are)
    if subset:
        parts.append((len(subset), f"were polished on a subsampled set (see the fit config below), where params.jsonl "
                                   f"holds the subset's value, up to {max(dev[k] for k in subset):.2%} away"))
    if moved:
        parts.append((len(moved), f"are anisotropic models' fits to isotropic materials, made on the 4-D sets "
                                  f"(params.jsonl holds that set's value) and scored on the isotropic standard set, "
                                  f"up to {max(dev[k] for k in moved):.2%} away"))
    if len(parts) == 1:  # "the other 56 were ...", not "of the other 56, 56 were ..."
        return text + f"; the other {parts[0][0]} {parts[0][1]}."
    return (text + f"; of the other {len(moved) + len(subset)}, " + "; ".join(f"{n} {what}" for n, what in parts)
            + ".")


def channel_scale_text(table) -> str:
    """The note on MERL's per-channel scale factors and the published fits, with the least-squares per-channel
    scales measured on this data."""
    scales = np.array([s for s in table.channel_scale.values() if all(np.isfinite(s)) and s[0] > 0])
    note = ("**Channel scale.** MERL's data carries per-channel scale factors, G and B 1.15× and 1.66× relative "
            "to R (docs/formats.md); a fit made to data without them has G and B that much lower than this "
            "data. So the published error is shown both as given and with the published model's G, B output "
            "multiplied by (1.15, 1.66), and the comparison is fair both ways.")
    if scales.size:
        rel_s = scales / scales[:, :1]
        note += (f" Check from this data: the least-squares per-channel scale that best matches each published fit "
                 f"to the data has median G/R = {np.median(rel_s[:, 1]):.3g} and B/R = {np.median(rel_s[:, 2]):.3g} "
                 f"over {len(scales)} published fits.")
    return note


def config_text(config, four_d: bool = False) -> str:
    """A FitConfig in words; `four_d` adds the resolutions of the 4-D sets (a report with anisotropic pairs)."""
    if config is None:
        return "–"
    sets = f"coarse stride {tuple(config.coarse_stride)}, full stride {tuple(config.full_stride)}, "
    if four_d:
        sets = (f"isotropic sets: coarse stride {tuple(config.coarse_stride)}, full stride "
                f"{tuple(config.full_stride)}; 4-D sets: coarse resolution {_resolution(config.coarse_resolution)}, "
                f"full resolution {_resolution(config.full_resolution)}; ")
    return (sets + f"polish {'on' if config.polish else 'off'}, "
            f"{_or_model(config.grid_points)} grid starts, {_or_model(config.n_starts)} LM runs, "
            f"max {config.max_steps} steps")


def _resolution(res) -> str:
    from brdffit.measure_aniso import RESOLUTIONS

    dims = RESOLUTIONS[res] if isinstance(res, str) else tuple(res)
    return (f"“{res}” " if isinstance(res, str) else "") + "(" + " × ".join(str(d) for d in dims) + " bins)"


def _or_model(value) -> str:
    return "the model's" if value is None else str(value)


def scoring_sets_text(table) -> str:
    """Which set each material's errors are on, when the report has an anisotropic material or model ("" when
    every material and model is isotropic: then everything is on the isotropic standard set)."""
    from brdffit.report.table import ANISOTROPIC_SET, anisotropic_models

    aniso_mats = [m for m in table.materials if table.scoring_set.get(m) == ANISOTROPIC_SET]
    aniso_models = anisotropic_models(table.models)
    if not aniso_mats and not aniso_models:
        return ""
    out = []
    if aniso_mats:
        out.append(f"{len(aniso_mats)} of the {len(table.materials)} materials are anisotropic (their reflectance "
                   "depends on the half vector's azimuth φh): every model's fit to them, isotropic or not, is made "
                   "and scored on the 4-D standard set over (θh, φh, θd, φd) with the same θ < 80° cut and the "
                   "measure weights generalised (docs/metric.md, \"Anisotropic measurement sets\"), in the "
                   "material's tangent frame.")
    iso = len(table.materials) - len(aniso_mats)
    if iso:
        more = (" The anisotropic models' fits to them are made on the 4-D sets (on the isotropic set, φh = 0 "
                "leaves their second roughness free) and scored on the isotropic standard set like the others."
                if aniso_models else "")
        out.append(f"The other {iso} material(s) are scored on the isotropic standard set.{more}")
    out.append("So every error in one material's row is on one set; the set of each row is errors.csv's `set`.")
    return " ".join(out)


def anisotropic_conclusions(gain, siblings) -> list[str]:
    """The conclusions on anisotropy: the gain of the best anisotropic model on each anisotropic target, and
    whether the anisotropic models match their isotropic siblings on the isotropic materials."""
    out = []
    if gain:
        parts = [f"{r['material']} {r['ratio']:.3g}× ({r['aniso']} {fmt(r['error_aniso'])} vs {r['iso']} "
                 f"{fmt(r['error_iso'])})" for r in gain]
        out.append("On the anisotropic targets the best anisotropic model's error is below the best isotropic "
                   "one's by: " + "; ".join(parts) + ".")
    if siblings:
        dev = lambda r: max(abs(r["max_ratio"] - 1.0), abs(r["min_ratio"] - 1.0))  # noqa: E731
        worst = max(siblings, key=dev)
        out.append(f"On the isotropic materials the anisotropic models stay within {pct(dev(worst))} of "
                   f"their isotropic siblings (largest: {worst['model']} vs {worst['sibling']}); median ratios "
                   + ", ".join(f"{r['model']} {fmt(r['median_ratio'], 5)}" for r in siblings) + ".")
    return out
