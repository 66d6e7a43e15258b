"""`brdffit fit`: fit models to materials in batches, appending each result as it finishes (docs/cli.md).

The results file is only ever appended to, unless the caller asks to start afresh (`overwrite`). Every record
carries the `settings` that produced it (`fit_settings`: the brdffit version and the model's FitConfig,
metric and strides included); a resumed run refuses, with one line, to add records of a model to a file
whose records of that model were made with other settings. Bad inputs (an unreadable file, a material whose
data has no valid bin) are skipped, each named with its reason; the good ones are fitted and written.
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from brdffit import results as results_io
from brdffit._version import __version__
from brdffit.data.sources import SUFFIXES, load_materials
from brdffit.errors import BrdffitError, DataError, ResultsError
from brdffit.fit import FitConfig, fit_sampled, pair_config, sample_materials
from brdffit.metrics import valid_mask
from brdffit.models import get_model
from brdffit.progress import Progress


class Written(list):
    """The records `run_fits` wrote (a list), with `skipped`: one line per input that was not fitted, naming
    it and saying why."""

    def __init__(self, records=(), skipped=()):
        super().__init__(records)
        self.skipped = list(skipped)


def _set_key(config: FitConfig) -> tuple:
    """What decides a config's two measurement sets (`brdffit.fit.config_sets`)."""
    if config.anisotropic:
        return ("4-D", config.coarse_resolution, config.full_resolution)
    return ("isotropic", config.coarse_stride, config.full_stride)


def fit_settings(config: FitConfig) -> dict:
    """What produced a record, as stored in its "settings": the brdffit version, the objective and the whole
    FitConfig (strides of the coarse and full sets, starts, steps, tolerances, polish)."""
    return {"brdffit": __version__, "metric": config.metric, "config": json.loads(json.dumps(asdict(config)))}


def _comparable(settings: dict) -> dict:
    """Settings less the version: records of two versions with one config may be mixed (the version differing
    is reported, not refused). A FitConfig field that a record lacks was added after it was written, with a
    default that keeps the earlier behaviour (the rule for new fields), so it compares as that default: a file
    written before the 4-D sets existed resumes. The fields of the other kind of set than the config's are
    left out (an isotropic fit does not depend on the 4-D resolutions, nor a 4-D fit on the strides)."""
    out = {k: v for k, v in settings.items() if k != "brdffit"}
    if isinstance(out.get("config"), dict):
        cfg = {**fit_settings(FitConfig())["config"], **out["config"]}
        unused = ("coarse_stride", "full_stride") if cfg["anisotropic"] else ("coarse_resolution", "full_resolution")
        out["config"] = {k: v for k, v in cfg.items() if k not in unused}
    return out


def _describe(settings: dict) -> str:
    cfg = settings.get("config", {})
    diffs = ", ".join(f"{k}={v}" for k, v in cfg.items() if k != "metric")
    return f"metric {settings.get('metric')}, {diffs}"


def _differences(a: dict, b: dict) -> str:
    ca, cb = _comparable(a).get("config", {}), _comparable(b).get("config", {})
    keys = [k for k in dict.fromkeys([*ca, *cb]) if ca.get(k) != cb.get(k)]
    if not keys:
        return _describe(a)
    return ", ".join(f"{k} {ca.get(k)} vs {cb.get(k)}" for k in keys)


def load_inputs(data_specs) -> tuple[list, list[str]]:
    """(materials, skipped) of DATA specs: each file (a directory's too) is loaded on its own, so one bad file
    skips only itself; `skipped` holds one message per bad input, naming it. A source named twice is kept
    once. Raises `DataError` when no input is usable (with the reason of the first)."""
    specs = [data_specs] if isinstance(data_specs, str | Path) else list(data_specs)
    materials, skipped, seen = [], [], set()
    for spec in specs:
        path = Path(spec) if not (isinstance(spec, str) and spec.startswith("synthetic:")) else None
        if path is not None and path.is_dir():
            units = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in SUFFIXES) or [spec]
        else:
            units = [spec]
        for unit in units:
            try:
                found = load_materials(unit)
            except DataError as e:
                skipped.append(str(e))
                continue
            for m in found:
                key = m.source if m.kind == "synthetic" else str(Path(m.source).resolve())
                if key not in seen:
                    seen.add(key)
                    materials.append(m)
    if not materials:
        more = f" (and {len(skipped) - 1} more bad input(s))" if len(skipped) > 1 else ""
        raise DataError((skipped[0] if skipped else "no materials given") + more)
    return materials, skipped


def _prepare_out(out: Path, resume: bool, overwrite: bool, skip_damaged: bool, stream) -> list[dict]:
    """Make `out` ready to append to; returns its records (only read when resuming)."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        if overwrite:
            out.write_text("")
            return []
        cut = results_io.repair(out)
    except OSError as e:
        raise ResultsError(f"{out}: cannot prepare the results file ({e.strerror or e})") from None
    if cut:
        stream.write(f"{out}: cut a partial last line ({cut} bytes) left by an interrupted write\n")
    if not resume:
        return []
    records, damaged = results_io.scan(out)
    if damaged:
        if not skip_damaged:
            raise ResultsError(
                results_io.describe_damaged(out, damaged) + "; fix or remove it, or rerun with --skip-damaged"
            )
        side = results_io.set_aside(out, damaged)
        stream.write(f"warning: {results_io.describe_damaged(out, damaged)}: skipped, moved to {side}\n")
    return records


def _closest(have: dict, candidates: list[dict]) -> dict:
    """The candidate settings of the same set kind as `have` (isotropic or 4-D), else the first."""
    kind = have.get("config", {}).get("anisotropic", False)
    return next((w for w in candidates if w["config"].get("anisotropic", False) == kind), candidates[0])


def _check_settings(out: Path, records: list[dict], wanted: dict[str, list], stream) -> None:
    """Refuse (ResultsError) a resumed run whose models have records in `out` made with other settings."""
    unrecorded, versions = 0, set()
    for rec in records:
        model = rec.get("model")
        if model not in wanted:
            continue
        have = rec.get("settings")
        if not isinstance(have, dict):
            unrecorded += 1
            continue
        if all(_comparable(have) != _comparable(w) for w in wanted[model]):
            raise ResultsError(
                f"{out}: its {model} fit of {rec.get('material')!r} was made with other settings "
                f"({_differences(have, _closest(have, wanted[model]))}: file vs this run); resume with the same "
                "settings, write to another --out, or start afresh with --overwrite"
            )
        if have.get("brdffit") != __version__:
            versions.add(str(have.get("brdffit")))
    if unrecorded:
        stream.write(
            f"warning: {out}: {unrecorded} record(s) of these models carry no settings (written before brdffit "
            "recorded them); resuming as if they matched\n"
        )
    if versions:
        stream.write(f"note: {out}: resuming records of brdffit {', '.join(sorted(versions))} with {__version__}\n")


def _note_other_settings(out: Path, wanted: dict[str, list], stream) -> None:
    """Appending (not resuming) to a file whose records of these models were made with other settings is
    allowed (each record carries its own), but said once, so a mixed file is never a surprise."""
    try:
        records, _ = results_io.scan(out)
    except ResultsError:
        return
    models = sorted(
        {
            r["model"]
            for r in records
            if r["model"] in wanted
            and isinstance(r.get("settings"), dict)
            and all(_comparable(r["settings"]) != _comparable(w) for w in wanted[r["model"]])
        }
    )
    if models:
        stream.write(
            f"note: {out} already holds {', '.join(models)} records made with other settings; appending "
            "(each record carries its settings; --resume would refuse)\n"
        )


def _usable(mat, data_full) -> str:
    """'' if the material's data has a valid bin, else why it cannot be fitted (naming its source)."""
    if bool(np.any(np.asarray(valid_mask(data_full)))):
        return ""
    return f"{mat.source}: every bin of the data is invalid (negative or non-finite); nothing to fit"


def run_fits(
    data_specs,
    model_names,
    out,
    resume: bool = False,
    config: FitConfig = FitConfig(),
    batch_size: int | None = None,
    stream=None,
    model_configs: dict | None = None,
    overwrite: bool = False,
    skip_damaged: bool = False,
    ngan_fits=None,
) -> Written:
    """Fit every model to every material; append each record to `out` as soon as its batch finishes.

    `out` is appended to (a partial last line from an interrupted write is cut first); `overwrite` empties it
    first instead. With `resume`, pairs already in `out` are skipped, after checking that the file's records
    of these models were made with the same settings (else `ResultsError`); a damaged line is an error, or,
    with `skip_damaged`, is reported and moved to `<out>.damaged`. `model_configs` maps a model name to its
    own FitConfig (the others use `config`); materials are sampled once per distinct pair of measurement
    sets. Bad inputs are skipped and listed in the result's `skipped` (and on `stream`). Returns the records
    written by this call.

    `ngan_fits` (a results file, for fits with the Löw E2 objective): where it holds a pair's fit made with the
    same settings but the Ngan objective, the E2 stage starts from that fit instead of making it again
    (`_ngan_starts`; the record's `iterations` then add the Ngan fit's, its `seconds` are the E2 stage's).
    """
    import jax

    if resume and overwrite:
        raise BrdffitError("--resume and --overwrite exclude each other (resume keeps the file, overwrite empties it)")
    model_configs = dict(model_configs or {})
    stream = stream if stream is not None else sys.stderr
    for name in model_names:
        get_model(name)  # unknown names fail before any work
    cfg_of = {name: model_configs.get(name, config) for name in model_names}
    materials, skipped = load_inputs(data_specs)
    # a model's settings: one per set kind its pairs use (isotropic, 4-D; `pair_config`)
    settings = {
        name: [fit_settings(c) for c in dict.fromkeys(pair_config(cfg, get_model(name), m) for m in materials)]
        for name, cfg in cfg_of.items()
    }
    for why in skipped:
        stream.write(f"skipped: {why}\n")
    out = Path(out)
    records = _prepare_out(out, resume, overwrite, skip_damaged, stream)
    done = set()
    if resume:
        _check_settings(out, records, settings, stream)
        done = {(r["material"], r["model"]) for r in records}
    elif not overwrite:
        _note_other_settings(out, settings, stream)
    batch_size = batch_size or len(jax.devices())
    total = sum((m.name, model) not in done for m in materials for model in model_names)
    progress = Progress(total, "fits", stream=stream)
    if resume and done:
        stream.write(f"resuming: {len(done)} fits already in {out}, {total} to go\n")
    written = Written(skipped=skipped)
    ngan_records = _latest_records(ngan_fits)
    bad: set[str] = set()  # names of materials found unusable while sampling
    for start in range(0, len(materials), batch_size):
        chunk = materials[start : start + batch_size]
        todo = [(model, [m for m in chunk if (m.name, model) not in done]) for model in model_names]
        if not any(mats for _, mats in todo):
            continue
        progress.show(f"sampling {', '.join(m.name for m in chunk)}")
        sampled = {}  # per pair of sets: {material name: (coarse, full)}, shared by the models that use them
        for model, mats in todo:
            by_cfg: dict[FitConfig, list] = {}  # the chunk's materials of this model, by their pair's config
            for m in mats:
                by_cfg.setdefault(pair_config(cfg_of[model], get_model(model), m), []).append(m)
            for cfg, group in by_cfg.items():
                sets = _set_key(cfg)
                if sets not in sampled:
                    sampled[sets] = _sample_each(chunk, cfg, bad, written.skipped, stream)
                ok = [m for m in group if m.name in sampled[sets]]
                progress.done += len(group) - len(ok)
                if not ok:
                    continue
                starts = _ngan_starts(ngan_records, model, cfg, ok)
                started = [m for m in ok if m.name in starts]
                for part, ngan in ((started, [starts[m.name] for m in started]),
                                   ([m for m in ok if m.name not in starts], None)):
                    if not part:
                        continue
                    data_c = np.stack([sampled[sets][m.name][0] for m in part])
                    data_f = np.stack([sampled[sets][m.name][1] for m in part])
                    res_all = fit_sampled(part, data_c, data_f, model, cfg,
                                          ngan_params=None if ngan is None else [r["params"] for r in ngan])
                    for i, res in enumerate(res_all):
                        if ngan is not None:
                            res.iterations += int(ngan[i].get("iterations", 0))
                        rec = {**res.to_json(), "settings": fit_settings(cfg)}
                        results_io.append_result(out, rec)
                        written.append(rec)
                        progress.step(1, f"{model:<18} {res.material:<28} error {res.error:.4g}")
    if bad and len(bad) == len(materials):
        raise DataError(f"no usable input: {len(written.skipped)} skipped (named above); nothing was fitted")
    return written


def _latest_records(path) -> dict:
    """{(material, model): record} of a results file, the latest line of a pair winning ({} without a file)."""
    if path is None or not Path(path).is_file():
        return {}
    return {(r.get("material"), r.get("model")): r for r in results_io.read_results(path)}


def _ngan_starts(ngan_records: dict, model: str, cfg: FitConfig, materials) -> dict:
    """{material name: record} of the Ngan fits (`_latest_records` of a file) that an E2 fit of `model` with `cfg`
    may start from: made with `cfg`'s settings but the Ngan objective (the version may differ, as on resume), with
    params that map back to the model's box coordinates (`brdffit.fit.space.coordinates_of`)."""
    from dataclasses import replace

    from brdffit.fit.space import coordinates_of

    if cfg.metric != "low-e2":
        return {}
    want = _comparable(fit_settings(replace(cfg, metric="ngan")))
    space = get_model(model).fit_space()
    out = {}
    for m in materials:
        r = ngan_records.get((m.name, model))
        if r and "settings" in r and _comparable(r["settings"]) == want:
            if coordinates_of(space, r["params"]) is not None:
                out[m.name] = r
    return out


def _sample_each(chunk, cfg: FitConfig, bad: set, skipped: list, stream) -> dict:
    """{name: (data_coarse, data_full)} of the chunk's usable materials; each unusable one is reported once
    (added to `bad` and `skipped`) and left out."""
    out = {}
    for mat in chunk:
        if mat.name in bad:
            continue
        try:
            data_c, data_f = sample_materials([mat], cfg)
            why = _usable(mat, data_f[0])
        except DataError as e:  # e.g. a MERL table read on first use that turns out unreadable
            why = str(e)
        if why:
            bad.add(mat.name)
            skipped.append(why)
            stream.write(f"skipped: {why}\n")
            continue
        out[mat.name] = (data_c[0], data_f[0])
    return out


def summary_table(records: list[dict]) -> str:
    """Per model: fits, median / mean error, converged count, median seconds."""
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
