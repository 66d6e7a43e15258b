"""`brdffit report` on a 3-material synthetic subset (quick fit config, no renders): the files it writes agree
with each other — errors.csv with params.jsonl, the summary with errors.csv — and the documents reference
figures that exist."""

from __future__ import annotations

import base64
import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from shared_data import NBRDF_DIR

from brdffit import report
from brdffit.cli import report as report_command

MATERIALS = ["synthetic:chalk", "synthetic:gold", "synthetic:two-lobe-plastic"]
MODELS = ["lambert", "blinn-phong", "phong"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    res = report.build_report(MATERIALS, out, models=MODELS, render=False, quick=True)
    return out, res


def _csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_errors_csv_matches_params_jsonl(built):
    """Each errors.csv Ngan cell is the standard-set error of that pair's params.jsonl params (recomputed here
    independently); the fits were made with --quick, so the params.jsonl `error` (the fitter's value on its
    subsampled set) is close to it but not equal."""
    import jax.numpy as jnp

    from brdffit import metrics
    from brdffit.data.sources import load_materials
    from brdffit.measure import standard_set
    from brdffit.models import get_model

    out, _ = built
    records = [json.loads(line) for line in (out / "params.jsonl").read_text().splitlines() if line.strip()]
    jsonl = {(r["material"], r["model"]): r for r in records}
    rows = _csv(out / "errors.csv")
    assert [r["material"] for r in rows] == ["chalk", "gold", "two-lobe-plastic"]
    assert {(r["material"], m) for r in rows for m in MODELS} == set(jsonl)
    mset = standard_set()
    for r in rows:
        data = jnp.asarray(load_materials(f"synthetic:{r['material']}")[0].sample(mset))
        for m in MODELS:
            rec, model = jsonl[(r["material"], m)], get_model(m)
            f = model.eval(model.params_from(rec["params"]), mset.wi, mset.wo)
            std = float(metrics.ngan_error(f, data, mset))
            assert float(r[f"ngan:{m}"]) == pytest.approx(std, rel=1e-9)
            assert float(r[f"ngan:{m}"]) == pytest.approx(rec["error"], rel=0.1)
            e2 = float(r[f"e2:{m}"])
            assert np.isfinite(e2) and e2 >= 0
    assert {r["class"] for r in rows} == {"diffuse", "metal", "plastic"}


def test_e2_is_the_standard_set_metric(built):
    """E2 in errors.csv is metrics.low_e2 of the params on the standard set."""
    import jax.numpy as jnp

    from brdffit import metrics
    from brdffit.data.sources import load_materials
    from brdffit.measure import standard_set
    from brdffit.models import get_model

    out, _ = built
    rec = next(json.loads(line) for line in (out / "params.jsonl").read_text().splitlines()
               if json.loads(line)["material"] == "gold" and json.loads(line)["model"] == "blinn-phong")
    mset = standard_set()
    model = get_model("blinn-phong")
    f = model.eval(model.params_from(rec["params"]), mset.wi, mset.wo)
    data = jnp.asarray(load_materials("synthetic:gold")[0].sample(mset))
    row = next(r for r in _csv(out / "errors.csv") if r["material"] == "gold")
    assert float(row["e2:blinn-phong"]) == pytest.approx(float(metrics.low_e2(f, data, mset)), rel=1e-9)


def test_summary_matches_errors_csv(built):
    out, res = built
    rows = _csv(out / "errors.csv")
    summary = {r["model"]: r for r in _csv(out / "summary.csv")}
    assert set(summary) == set(MODELS)
    errs = {m: np.array([float(r[f"ngan:{m}"]) for r in rows]) for m in MODELS}
    best = [min(MODELS, key=lambda m, r=r: float(r[f"ngan:{m}"])) for r in rows]
    for m in MODELS:
        s = summary[m]
        assert float(s["median"]) == pytest.approx(np.median(errs[m]), rel=1e-12)
        assert float(s["mean"]) == pytest.approx(np.mean(errs[m]), rel=1e-12)
        assert float(s["p90"]) == pytest.approx(np.percentile(errs[m], 90), rel=1e-12)
        assert int(s["best"]) == best.count(m)
    # the returned summary and the Markdown table carry the same numbers
    md = (out / "index.md").read_text()
    for r in res["summary"]:
        assert f"| {r['model']} | 3 | {r['median']:.4g} |" in md


def test_documents_reference_existing_figures(built):
    out, res = built
    md = (out / "index.md").read_text()
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert refs and "figures/sorted_errors.png" in refs
    for ref in refs:
        assert (out / ref).is_file(), ref
    assert any(r.startswith("figures/slice_") for r in refs) and any(r.startswith("figures/lobes_") for r in refs)
    assert not any("spheres_" in r for r in refs)  # --no-render
    assert set(Path(p).name for p in res["figures"]) == {Path(r).name for r in refs}
    # every referenced figure is embedded in the HTML, which links nothing outside itself
    page = (out / "index.html").read_text()
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(embedded) == len(refs)
    assert {base64.b64decode(e) for e in embedded} == {(out / r).read_bytes() for r in refs}
    assert not re.search(r'(src|href)="(?!data:)[^"#]', page)
    # every table scrolls sideways in a box of its own (the per-class table of 20 models is wider than the page)
    assert page.count("<table>") == page.count('<div class="wide"><table>') > 0
    assert ".wide{overflow-x:auto" in page
    assert "<em>best</em> counts" in page and "*best*" not in page  # the Markdown's emphasis, not its asterisks
    for needle in ("Conclusions", "synthetic bank", "sqrt( Σ_b w_b", "wall time",
                   "blinn-phong vs phong"):
        assert needle in md, needle


def test_rebuild_reuses_fits(built, tmp_path):
    """A rerun into the same folder fits nothing; --results seeds a fresh folder without writing FILE."""
    out, _ = built
    before = (out / "params.jsonl").read_text()
    res = report.build_report(MATERIALS[:2], tmp_path, models=MODELS[:2], render=False, quick=True,
                              results=out / "params.jsonl")
    assert (out / "params.jsonl").read_text() == before
    copied = [json.loads(line) for line in (tmp_path / "params.jsonl").read_text().splitlines()]
    assert len(copied) == 4 and all(r["material"] in ("chalk", "gold") for r in copied)
    assert "0 new fits" in (tmp_path / "index.md").read_text()
    assert res["table"].materials == ["chalk", "gold"]


def test_rebuild_reads_every_score_from_the_cache(built, tmp_path):
    """A rebuild in a copy of the folder fits nothing and scores nothing (the quick fits' standard-set scores are
    read from .cache/, brdffit.report.cache), writes the same errors.csv and says in its timing line what it
    read; the cache has one line per (material, model) scored."""
    import shutil

    out, _ = built
    lines = [json.loads(s) for s in (out / ".cache" / "scores.jsonl").read_text().splitlines()]
    assert sorted((r["material"], r["model"]) for r in lines) == sorted(
        (m.split(":")[1], k) for m in MATERIALS for k in MODELS)
    shutil.copy(out / "params.jsonl", tmp_path / "params.jsonl")
    shutil.copytree(out / ".cache", tmp_path / ".cache")
    report.build_report(MATERIALS, tmp_path, models=MODELS, render=False, quick=True)
    assert (tmp_path / "errors.csv").read_text() == (out / "errors.csv").read_text()
    assert (tmp_path / ".cache" / "scores.jsonl").read_text() == (out / ".cache" / "scores.jsonl").read_text()
    md = (tmp_path / "index.md").read_text()
    assert "0 new fits" in md and f"{len(lines)} standard-set scores and 0 sphere renders were read from" in md


def test_merl_class_table_covers_the_nbrdf_set():
    classes = report.merl_classes()
    assert len(classes) == 100
    assert set(classes.values()) <= set(report.CLASSES)
    for cls in report.FIGURE_CLASSES:
        assert cls in classes.values()
    nbrdf = NBRDF_DIR
    if nbrdf.is_dir():
        assert {p.stem for p in nbrdf.glob("*.h5")} == set(classes)


def test_bad_input_is_a_one_line_error(tmp_path, capsys):
    """Unknown data or model raise BrdffitError (the CLI prints it as one line, exit 2)."""
    import argparse

    from brdffit.cli import VERBS, main
    from brdffit.errors import BrdffitError

    parser = argparse.ArgumentParser()
    report_command.add_arguments(parser)
    for argv in (["synthetic:nope"], ["synthetic:chalk", "--model", "no-such-model"]):
        args = parser.parse_args(argv + ["--out", str(tmp_path), "--no-render", "--quick"])
        with pytest.raises(BrdffitError):
            report_command.run(args)
    assert "report" in VERBS
    assert main(["report", "synthetic:nope", "--out", str(tmp_path), "--no-render", "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("brdffit: error:") and "\n" not in err


def test_cli_report_verb_writes_the_report(tmp_path, capsys):
    """`brdffit report DATA --model ... --out DIR` through the CLI entry point: exit 0, the files exist, and
    the one-line summary names the output."""
    from brdffit.cli import main

    out = tmp_path / "rep"
    assert main(["report", "synthetic:chalk", "--model", "lambert", "--out", str(out), "--no-render", "--quick"]) == 0
    for name in ("index.md", "index.html", "errors.csv", "summary.csv", "params.jsonl"):
        assert (out / name).is_file(), name
    assert f"wrote {out / 'index.md'}" in capsys.readouterr().out


def test_model_option_spellings_and_defaults_in_help():
    """--model NAME is repeatable; the older --models NAME ... still parses into the same list and is hidden from
    the help; every option's help states its default."""
    import argparse

    parser = argparse.ArgumentParser()
    report_command.add_arguments(parser)
    assert parser.parse_args([]).model is None
    assert parser.parse_args(["--model", "ggx", "--model", "ward"]).model == ["ggx", "ward"]
    assert parser.parse_args(["--models", "ggx", "ward", "--model", "phong"]).model == ["ggx", "ward", "phong"]
    assert "--models" not in parser.format_help()
    for action in parser._actions:
        if action.help not in (None, argparse.SUPPRESS) and action.dest != "help":
            assert "(default:" in action.help, action.dest


def test_default_set_has_every_model_after_ngan():
    """The report's default set: the Ngan et al. 2005 fitted models, ggx2 and every model after Ngan (≥ 20)."""
    from brdffit.models import REGISTRY
    from brdffit.report.build import default_models

    models = default_models()
    assert len(models) >= 20 and len(set(models)) == len(models)
    assert {n for n, m in REGISTRY.items() if "post-ngan" in m.tags or m.fitted} | {"ggx2"} == set(models)
    for name in ("low-smooth", "low-microfacet", "low-cook-torrance", "low-ashikhmin-shirley", "sgd", "student-t",
                 "epd", "ward-gmd"):
        assert name in models


def test_recomputation_note_counts_the_fits_made_elsewhere():
    """The note under the metric says how many table errors equal the fitter's own and why the others differ:
    "the other 2 were polished on a subsampled set", not "of the other 2, 2 were ..."; with both kinds, each
    is counted."""
    from brdffit.report.prose import recomputation_text
    from brdffit.report.table import ANISOTROPIC_SET, ISOTROPIC_SET, Table

    t = Table(materials=["a", "b", "c"], classes={}, models=["ggx"])
    for mat, fitted, table in (("a", 0.01, 0.01), ("b", 0.01, 0.011), ("c", 0.01, 0.012)):
        t.records[(mat, "ggx")] = {"settings": {"config": {}}}
        t.fit_error[(mat, "ggx")], t.ngan[(mat, "ggx")] = fitted, table
    text = recomputation_text(t)
    assert "For 1 of 3 fits it agrees with the params.jsonl `error` to 1e-6; the other 2 were polished on a " \
           "subsampled set" in text and "up to 20.00% away" in text
    t.records[("c", "ggx")] = {"settings": {"config": {"anisotropic": True}}}  # a 4-D fit scored on the iso set
    t.scoring_set = {"a": ISOTROPIC_SET, "b": ISOTROPIC_SET, "c": ISOTROPIC_SET}
    text = recomputation_text(t)
    assert "; of the other 2, 1 were polished on a subsampled set" in text
    assert "; 1 are anisotropic models' fits to isotropic materials" in text
    t.scoring_set["c"] = ANISOTROPIC_SET  # scored on the 4-D set it was fitted on: a subset fit, not a moved one
    assert "the other 2 were polished" in recomputation_text(t)
