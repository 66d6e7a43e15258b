"""`brdffit fit`: fit models to materials in batches, appending each result as it finishes (DESIGN.md §8)."""

from __future__ import annotations

import sys
from pathlib import Path

import jax

from brdffit import results as results_io
from brdffit.data.sources import load_materials
from brdffit.fit import FitConfig, fit_sampled, sample_materials
from brdffit.models import get_model
from brdffit.progress import Progress


def run_fits(
    data_specs,
    model_names,
    out,
    resume: bool = False,
    config: FitConfig = FitConfig(),
    batch_size: int | None = None,
    stream=None,
    model_configs: dict | None = None,
) -> list[dict]:
    """Fit every model to every material; append each record to `out` as soon as its batch finishes.

    With `resume`, pairs already in `out` are skipped (and a partial last line from an interrupted write is
    cut). Without it, `out` is started afresh. `model_configs` maps a model name to its own FitConfig (the
    others use `config`); materials are sampled once per distinct pair of measurement sets. Returns the
    records written by this call.
    """
    model_configs = dict(model_configs or {})
    stream = stream if stream is not None else sys.stderr
    for name in model_names:
        get_model(name)  # unknown names fail before any work
    materials = load_materials(data_specs)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if resume:
        results_io.repair(out)
        done = results_io.done_pairs(out)
    else:
        out.write_text("")
        done = set()
    batch_size = batch_size or len(jax.devices())
    total = sum((m.name, model) not in done for m in materials for model in model_names)
    progress = Progress(total, "fits", stream=stream)
    if resume and done:
        stream.write(f"resuming: {len(done)} fits already in {out}, {total} to go\n")
    written = []
    for start in range(0, len(materials), batch_size):
        chunk = materials[start : start + batch_size]
        todo = [(model, [m for m in chunk if (m.name, model) not in done]) for model in model_names]
        if not any(mats for _, mats in todo):
            continue
        progress.show(f"sampling {', '.join(m.name for m in chunk)}")
        sampled = {}  # once per material and pair of sets, shared by the models that use them
        for model, mats in todo:
            if not mats:
                continue
            cfg = model_configs.get(model, config)
            sets = (cfg.coarse_stride, cfg.full_stride)
            if sets not in sampled:
                sampled[sets] = sample_materials(chunk, cfg)
            data_c, data_f = sampled[sets]
            idx = [chunk.index(m) for m in mats]
            for res in fit_sampled(mats, data_c[idx], data_f[idx], model, cfg):
                rec = res.to_json()
                results_io.append_result(out, rec)
                written.append(rec)
                progress.step(1, f"{model:<18} {res.material:<28} error {res.error:.4g}")
    return written


def summary_table(records: list[dict]) -> str:
    """Per model: fits, median / mean error, converged count, median seconds."""
    import numpy as np

    by_model: dict[str, list[dict]] = {}
    for r in records:
        by_model.setdefault(r["model"], []).append(r)
    rows = [
        f"{'model':<20} {'fits':>5} {'median error':>13} {'mean error':>11} {'converged':>10} {'s/fit':>7}"
    ]
    for model, rs in by_model.items():
        err = np.array([r["error"] if r["error"] is not None else np.nan for r in rs], dtype=float)
        secs = np.array([r["seconds"] for r in rs], dtype=float)
        conv = sum(bool(r["converged"]) for r in rs)
        rows.append(
            f"{model:<20} {len(rs):>5} {np.nanmedian(err):>13.5g} {np.nanmean(err):>11.5g} "
            f"{conv:>6}/{len(rs):<3} {np.median(secs):>7.2f}"
        )
    return "\n".join(rows)
