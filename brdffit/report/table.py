"""The report's table of numbers and every statistic computed from it: the per-model summary and ranking,
half-vector vs mirror lobes, the gain of two GGX lobes, per-class medians, and the comparison with the published
Ngan et al. 2005 fits (where ours is higher, and why)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from brdffit.report.classes import CLASSES
from brdffit.report.numbers import as_float

#: the names of the two sets a material's fits are scored on (`brdffit.report.scoring`; errors.csv's `set`)
ISOTROPIC_SET, ANISOTROPIC_SET = "standard", "4-D standard"


def record_config(rec: dict) -> dict:
    """The FitConfig fields a params.jsonl record says it was fitted with (`settings.config`; {} if none)."""
    return (rec.get("settings") or {}).get("config") or {}


def half_mirror_pairs() -> tuple[tuple[str, str], ...]:
    """(half-vector model, mirror model) pairs, from the models' `counterparts` ("mirror")."""
    from brdffit.models import REGISTRY

    return tuple((n, other) for n, m in REGISTRY.items() for rel, other in m.counterparts if rel == "mirror")


def two_lobe_pairs() -> tuple[tuple[str, str], ...]:
    """(one-lobe model, its two-lobe extension) pairs, from the models' `counterparts` ("one-lobe")."""
    from brdffit.models import REGISTRY

    return tuple((other, n) for n, m in REGISTRY.items() for rel, other in m.counterparts if rel == "one-lobe")


def two_lobe_models() -> set[str]:
    return {two for _, two in two_lobe_pairs()}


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
    published_gb: dict = field(default_factory=dict)  # -> same with G, B × scoring.GB_SCALE
    published_params: dict = field(default_factory=dict)
    channel_scale: dict = field(default_factory=dict)  # -> least-squares per-channel scale of the published fit
    e2_records: dict = field(default_factory=dict)  # (material, model) -> our fit made with the Löw E2 objective
    e2_fit: dict = field(default_factory=dict)  # -> that fit's E2 on the standard set
    # (material, model, source label) -> a published fit after Ngan et al. 2005 (Löw E1/E2, Bagher): "metric" it
    # was fitted with (None: not stated), its "ngan" error and "e2" on the standard set, "params", "where"
    later: dict = field(default_factory=dict)
    # material -> the set its errors are on (ISOTROPIC_SET or ANISOTROPIC_SET)
    scoring_set: dict = field(default_factory=dict)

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
    multi = two_lobe_models()
    single = [m for m in table.models if m not in multi]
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
            "best_one_lobe": best_single[m] if m not in multi else None,
            "median_e2": float(np.median(e2)) if e2.size else math.nan,
            "converged": sum(bool(r.get("converged")) for r in recs),
            "at_bound": sum(bool(r.get("at_bound")) for r in recs),
            "median_seconds": float(np.median([as_float(r.get("seconds")) for r in recs])) if recs else math.nan,
        })
    return rows


def anisotropic_models(models) -> list[str]:
    """The anisotropic models (`Model.anisotropic`) among `models`, in order."""
    from brdffit.models import get_model

    return [m for m in models if get_model(m).anisotropic]


def anisotropic_gain(table: Table) -> list[dict]:
    """Per material scored on the 4-D set (an anisotropic target), when the table has both kinds of model: the
    best anisotropic and the best isotropic model, their errors and the ratio best isotropic / best anisotropic
    (how much the second roughness buys; > 1: anisotropic lower)."""
    aniso = anisotropic_models(table.models)
    iso = [m for m in table.models if m not in aniso]
    if not aniso or not iso:
        return []
    out = []
    for mat in table.materials:
        if table.scoring_set.get(mat) != ANISOTROPIC_SET:
            continue
        a, i = table.best_model(mat, aniso), table.best_model(mat, iso)
        if a is None or i is None:
            continue
        ea, ei = table.ngan[(mat, a)], table.ngan[(mat, i)]
        out.append({"material": mat, "class": table.classes[mat], "aniso": a, "error_aniso": ea, "iso": i,
                    "error_iso": ei, "ratio": ei / ea if ea > 0 else math.inf})
    return out


def sibling_ratios(table: Table) -> list[dict]:
    """Per anisotropic model whose isotropic sibling (`counterparts` ("isotropic", M)) is in the table, over the
    isotropic materials (scored on the isotropic set): n, median and largest ratio E(anisotropic)/E(sibling) —
    1 where the fit comes out isotropic, as it should on isotropic data."""
    from brdffit.models import get_model

    out = []
    for m in anisotropic_models(table.models):
        sib = next((o for rel, o in get_model(m).counterparts if rel == "isotropic"), None)
        if sib is None or sib not in table.models:
            continue
        r = np.array([table.ngan[(k, m)] / table.ngan[(k, sib)] for k in table.materials
                      if table.scoring_set.get(k) == ISOTROPIC_SET and (k, m) in table.ngan and (k, sib) in table.ngan
                      and table.ngan[(k, sib)] > 0])
        if r.size:
            out.append({"model": m, "sibling": sib, "n": int(r.size), "median_ratio": float(np.median(r)),
                        "max_ratio": float(np.max(r)), "min_ratio": float(np.min(r))})
    return out


def rank_key(row: dict):
    """How models are ranked: median Ngan error, ties (e.g. ggx2 = ggx where the second lobe switches off)
    broken by the mean."""
    return (row["median"], row["mean"])


def half_vs_mirror(table: Table) -> list[dict]:
    """Per pairing (half-vector model, mirror model): n, wins of the half-vector lobe, median and geometric-
    mean error ratio half / mirror."""
    out = []
    for half, mirror in half_mirror_pairs():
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


def two_lobe_pair(table: Table) -> tuple[str, str] | None:
    """The first (one-lobe, two-lobe) pair of the registry with both models in the table."""
    return next(((a, b) for a, b in two_lobe_pairs() if a in table.models and b in table.models), None)


def two_lobe_gain(table: Table, one: str, two: str) -> list[dict]:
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

    def value(v) -> str:
        if isinstance(v, list | tuple):
            return "[" + ", ".join(f"{float(x):.3g}" for x in v) + "]"
        return f"{float(v):.3g}"

    return ", ".join(f"{n} {value(params[n])}" for n in names if n in params)


def _outside_bounds(model_name: str, params: dict) -> list[str]:
    """Published shape params that our fit cannot reach: the model's fit space says (by default, the bounds of
    its shape params; Lafortune's: cz < 0, since only the direction of (cxy, cz) with cz ≥ 0 is fitted)."""
    from brdffit.models import get_model
    from brdffit.models.space import outside_bounds

    model = get_model(model_name)
    space = model.fit_space()
    values = {k: v for k, v in params.items() if k in {p.name for p in model.shape_params}}
    if space.unreachable is not None:
        return space.unreachable(values)
    return outside_bounds(tuple(model.shape_params), values)


def _explain(model: str, rec: dict, published_params: dict, rel: float) -> str:
    """Why our fit's error is above a published fit's, from the two parameter sets: a bound our fit stopped at,
    published params our space cannot reach, LM not converged, a flat objective, or another local minimum."""
    why = []
    if rec.get("at_bound"):
        vals = ", ".join(f"{n} = {float(rec['params'][n]):.3g}" for n in rec["at_bound"]
                         if n in rec["params"] and not isinstance(rec["params"][n], list))
        why.append(f"our fit stopped at a bound ({vals or ', '.join(rec['at_bound'])})")
    outside = _outside_bounds(model, published_params)
    if outside:
        why.append("published " + "; ".join(outside))
    if not rec.get("converged"):
        why.append(f"our LM did not converge ({rec.get('iterations')} iterations)")
    if not why:
        if rel < 0.01:
            why.append(f"within {rel:.2%}: the optimiser's tolerance on a flat objective")
        else:
            why.append(f"another local minimum: published {_shape_text(model, published_params)} vs ours "
                       f"{_shape_text(model, rec['params'])}")
    return "; ".join(why)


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
        rel = ours / ref - 1.0
        rows.append({"material": mat, "model": model, "ours": ours, "published": pub, "published_gb": gb,
                     "excess": rel, "why": _explain(model, rec, pp, rel)})
    return rows


# ------------------------------------------------------------ published fits after Ngan (Löw 2012, Bagher 2012)

#: the report's order of the published sets after Ngan et al. 2005 (`brdffit.data.published.source_label`)
LATER_SOURCES = ("Löw et al. 2012 E1", "Löw et al. 2012 E2", "Bagher et al. 2012")


def later_pairs(table: Table, label: str, model: str, metric: str):
    """(materials, ours, published, our records) of one published set under one metric: the Ngan error of our
    Ngan fit, or the E2 of our E2-objective fit, against the published params' same error."""
    ours_d, recs, key = ((table.ngan, table.records, "ngan") if metric == "ngan"
                         else (table.e2_fit, table.e2_records, "e2"))
    mats = [m for m in table.materials if (m, model, label) in table.later
            and np.isfinite(ours_d.get((m, model), np.nan))]
    ours = np.array([ours_d[(m, model)] for m in mats], dtype=float)
    pub = np.array([table.later[(m, model, label)][key] for m in mats], dtype=float)
    return mats, ours, pub, [recs[(m, model)] for m in mats]


def later_groups(table: Table) -> list[tuple[str, str, str | None, str]]:
    """(source label, model, metric the published fits were made with, metric they are scored with) for every
    published set after Ngan in `table.later`: a set is scored with the metric it was fitted with, and a set
    whose metric is not stated (Bagher et al. 2012) with both the Ngan error and E2."""
    seen = sorted({(label, model, e["metric"]) for (_, model, label), e in table.later.items()},
                  key=lambda g: (LATER_SOURCES.index(g[0]) if g[0] in LATER_SOURCES else len(LATER_SOURCES),
                                 g[0], g[1]))
    return [(label, model, fitted, metric) for label, model, fitted in seen
            for metric in ([fitted] if fitted else ["ngan", "low-e2"])]


def later_comparison(table: Table) -> list[dict]:
    """Per published set after Ngan and scoring metric: n, medians of ours and published, the median ratio
    ours/published and the number of materials where ours is higher."""
    rows = []
    for label, model, fitted, metric in later_groups(table):
        mats, ours, pub, _ = later_pairs(table, label, model, metric)
        if not mats:
            continue
        rows.append({"source": label, "model": model, "fitted": fitted, "metric": metric, "n": len(mats),
                     "median_ours": float(np.median(ours)), "median_published": float(np.nanmedian(pub)),
                     "ratio": float(np.nanmedian(ours / pub)), "worse": int(np.sum(ours > pub))})
    return rows


def later_above(table: Table) -> list[dict]:
    """Every (material, published set, metric) after Ngan where our error is above the published params', with
    an explanation computed from the two fits."""
    rows = []
    for label, model, _, metric in later_groups(table):
        mats, ours, pub, recs = later_pairs(table, label, model, metric)
        for mat, o, p, rec in zip(mats, ours, pub, recs, strict=True):
            if not o > p:
                continue
            rel = o / p - 1.0
            rows.append({"material": mat, "source": label, "model": model, "metric": metric, "ours": float(o),
                         "published": float(p), "excess": rel,
                         "why": _explain(model, rec, table.later[(mat, model, label)]["params"], rel)})
    return rows
