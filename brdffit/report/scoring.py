"""Scoring of fitted and published params on the standard measurement set: the Ngan error and Löw E2 of
`brdffit.metrics` (docs/metric.md), one jitted evaluation per model and one jitted scorer for every
(params, material) pair.

The set is the material's: an isotropic material's fits (of isotropic and anisotropic models alike) are scored
on the isotropic standard set, an anisotropic material's (`Material.anisotropic`) on the 4-D standard set
(`brdffit.measure_aniso`, "standard"), so every error in one material's row is on one set."""

from __future__ import annotations

import functools
import math

import numpy as np

from brdffit.report.table import ANISOTROPIC_SET, ISOTROPIC_SET, Table, record_config

GB_SCALE = (1.0, 1.15, 1.66)  # MERL's per-channel factors of G and B relative to R (docs/formats.md)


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


def scoring_set_name(material) -> str:
    """The set a material's fits are scored on: `ANISOTROPIC_SET` for an anisotropic material, else
    `ISOTROPIC_SET`."""
    return ANISOTROPIC_SET if getattr(material, "anisotropic", False) else ISOTROPIC_SET


def scoring_set(material):
    """The MeasurementSet of `scoring_set_name(material)` (both builders are cached)."""
    from brdffit.measure import standard_set
    from brdffit.measure_aniso import anisotropic_set

    return anisotropic_set("standard") if scoring_set_name(material) == ANISOTROPIC_SET else standard_set()


def scored_on_standard_set(rec: dict, metric: str = "ngan", anisotropic: bool = False) -> bool:
    """Whether a record's own `error` and `e2` are its errors on the scoring set: it says (`settings`) it was
    fitted with the `metric` objective on the full set of that kind — the isotropic stride (1, 1, 1), or with
    `anisotropic` the 4-D "standard" resolution — and carries both numbers."""
    from brdffit.measure_aniso import RESOLUTIONS

    cfg = record_config(rec)
    if anisotropic:
        res = cfg.get("full_resolution", "standard")
        standard = res == "standard" if isinstance(res, str) else list(res) == list(RESOLUTIONS["standard"])
        on_set = bool(cfg.get("anisotropic")) and standard
    else:
        on_set = not cfg.get("anisotropic") and list(cfg.get("full_stride", ())) == [1, 1, 1]
    return (
        on_set
        and cfg.get("metric") == metric
        and all(isinstance(rec.get(k), int | float) and math.isfinite(rec[k]) for k in ("error", "e2"))
    )


def evaluate(table: Table, materials, published: dict | None, stream=None, later=None, cache=None) -> None:
    """Fill the standard-set columns of `table`: the Ngan error and E2 of every fit, the E2 of every
    E2-objective fit (`table.e2_records`), the errors of the Ngan et al. 2005 published params (as given and G, B
    rescaled) and both errors of the published fits after Ngan (`later`: (material, model, label, metric, params,
    where) tuples, into `table.later`). A fit made on the standard set brings its numbers in its record
    (`scored_on_standard_set`); only the others (subset fits, records of older versions) and the published params
    are evaluated here, one sampling of its scoring set (`scoring_set`) per material that needs one. With `cache`
    (a `brdffit.report.cache.ScoreCache`) each evaluation is looked up first and written as it is made."""
    score = _scorer()
    later_of = {}
    for entry in later or ():
        later_of.setdefault(entry[0], []).append(entry)
    for i, mat in enumerate(materials):
        aniso = scoring_set_name(mat) == ANISOTROPIC_SET
        table.scoring_set[mat.name] = scoring_set_name(mat)
        todo, todo_e2 = [], []
        for model in table.models:
            rec = table.records.get((mat.name, model))
            if rec is not None:
                if scored_on_standard_set(rec, anisotropic=aniso):
                    table.ngan[(mat.name, model)] = float(rec["error"])
                    table.e2[(mat.name, model)] = float(rec["e2"])
                else:
                    todo.append((model, rec))
            rec = table.e2_records.get((mat.name, model))
            if rec is not None:
                if scored_on_standard_set(rec, "low-e2", aniso):
                    table.e2_fit[(mat.name, model)] = float(rec["e2"])
                else:
                    todo_e2.append((model, rec))
        pubs = [(model, params) for (pm, model), params in (published or {}).items() if pm == mat.name]
        later_here = later_of.get(mat.name, [])
        if not todo and not todo_e2 and not pubs and not later_here:
            continue
        if stream is not None:
            stream.write(f"\rscoring on the standard set: {i + 1}/{len(materials)} {mat.name:<30}")
            stream.flush()
        scores = _Scores(mat, score, cache)
        for model, rec in todo:
            ngan, e2, _, _ = scores(model, rec["params"])
            table.ngan[(mat.name, model)] = ngan
            table.e2[(mat.name, model)] = e2
        for model, rec in todo_e2:
            table.e2_fit[(mat.name, model)] = scores(model, rec["params"])[1]
        for model, params in pubs:
            pm = mat.name
            ngan, _, gb, scale = scores(model, params)
            table.published[(pm, model)] = ngan
            table.published_gb[(pm, model)] = gb
            table.channel_scale[(pm, model)] = scale
            table.published_params[(pm, model)] = params
        for _, model, label, metric, params, where in later_here:
            ngan, e2, _, _ = scores(model, params)
            table.later[(mat.name, model, label)] = {"metric": metric, "ngan": ngan, "e2": e2,
                                                     "params": params, "where": where}
    if stream is not None:
        stream.write("\n")


class _Scores:
    """(model, params) -> (Ngan error, E2, G-B-rescaled Ngan error, per-channel scale) of one material on its
    scoring set; the set is sampled on the first value not found in the cache."""

    def __init__(self, material, score, cache):
        self.material, self.score, self.cache = material, score, cache
        self.mset = self.data = None

    def __call__(self, model: str, params: dict):
        def make():
            if self.mset is None:
                import jax.numpy as jnp

                self.mset = scoring_set(self.material)
                self.data = jnp.asarray(self.material.sample(self.mset))
            ngan, e2, gb, scale = self.score(_model_values(model, params, self.mset), self.data, self.mset)
            return (float(ngan), float(e2), float(gb), *(float(v) for v in np.asarray(scale)))

        if self.cache is None:
            v = make()
        else:
            from brdffit.report.cache import data_identity

            v = self.cache.get_or_make(make, {"material": self.material.name, "model": model}, what="score",
                                       model=model, params=params, set=scoring_set_name(self.material),
                                       data=data_identity(self.material))
        return v[0], v[1], v[2], tuple(v[3:6])
