"""`brdffit report` with published fits on two NBRDF materials (quick fit config, no renders): the Ngan et al.
2005 section and the section of the fits after Ngan (Löw et al. 2012 E1/E2, Bagher et al. 2012) — every
published set scored with the metric it was fitted with, against our fit made with that metric, the numbers in
errors.csv equal to an independent scoring of the published params, and the E2-objective fits in their own
file."""

from __future__ import annotations

import csv
import json

import jax.numpy as jnp
import numpy as np
import pytest

from brdffit import metrics, report
from brdffit.data.published import load_published
from brdffit.data.sources import load_materials
from brdffit.measure import standard_set
from brdffit.models import get_model

MATERIALS = ["alum-bronze", "blue-acrylic"]
MODELS = ["ward", "low-cook-torrance"]


@pytest.fixture(scope="module")
def built(tmp_path_factory, nbrdf_dir, published_dir):
    out = tmp_path_factory.mktemp("report-published")
    specs = [str(nbrdf_dir / f"{m}.h5") for m in MATERIALS]
    res = report.build_report(specs, out, models=MODELS, published=published_dir, render=False, quick=True)
    return out, res, published_dir


def _rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return {r["material"]: r for r in csv.DictReader(fh)}


def test_every_published_set_is_scored_with_its_metric(built):
    out, res, published_dir = built
    rows = _rows(out / "errors.csv")
    pub = load_published(published_dir)
    mset = standard_set()
    mats = {m.name: m for m in load_materials([str(p) for p in (published_dir.parent / "merl_nbrdf").glob("*.h5")
                                               if p.stem in MATERIALS])}
    checked = 0
    for mat in MATERIALS:
        data = jnp.asarray(mats[mat].sample(mset))
        for col, metric, model in (("published:low-e1:low-cook-torrance:ngan", "ngan", "low-cook-torrance"),
                                   ("published:low-e2:low-cook-torrance:e2", "low-e2", "low-cook-torrance"),
                                   ("published:ward", "ngan", "ward")):
            m = get_model(model)
            f = m.eval(m.params_from(pub.by_metric[metric][(mat, model)]), mset.wi, mset.wo)
            want = metrics.ngan_error(f, data, mset) if metric == "ngan" else metrics.low_e2(f, data, mset)
            np.testing.assert_allclose(float(rows[mat][col]), float(want), rtol=1e-12, err_msg=col)
            checked += 1
    assert checked == 6


def test_e2_objective_fits_are_compared_with_the_e2_sets(built):
    out, res, _ = built
    e2 = [json.loads(line) for line in (out / report.build.E2_FITS).read_text().splitlines()]
    assert {(r["material"], r["model"]) for r in e2} == {(m, "low-cook-torrance") for m in MATERIALS}
    assert all(r["settings"]["config"]["metric"] == "low-e2" for r in e2)
    rows = _rows(out / "errors.csv")
    table = res["table"]
    for mat in MATERIALS:
        for model in ("low-cook-torrance",):
            # our E2-objective fit, rescored on the standard set (quick: it was fitted on a subset)
            assert float(rows[mat][f"e2_objective:{model}"]) == pytest.approx(table.e2_fit[(mat, model)], rel=1e-12)
            # minimising E2 gives a lower E2 than the Ngan-error fit of the same model (both on the standard set)
            assert table.e2_fit[(mat, model)] < table.e2[(mat, model)] * (1 + 1e-9)
    # the Ngan section holds Ngan et al.'s sets only; Löw's E1 is in the later section
    assert {k[1] for k in table.published} == {"ward"}
    assert {(k[1], k[2]) for k in table.later} == {("low-cook-torrance", "Löw et al. 2012 E1"),
                                                  ("low-cook-torrance", "Löw et al. 2012 E2")}


def test_document_has_the_section_and_its_figure(built):
    out, res, _ = built
    md = (out / "index.md").read_text(encoding="utf-8")
    # the heading names the sets compared; a published set whose model is not in the run is named as not compared
    assert "## Published fits after Ngan: Löw et al. 2012\n" in md
    section = md.split("## Published fits after Ngan")[1].split("\n## ")[0]
    for src in ("Löw et al. 2012 E1", "Löw et al. 2012 E2"):
        assert src in section
    assert "Not compared, because their model is not among this report's models" in section
    assert "Bagher et al. 2012 (sgd, 2 material(s))" in section
    assert "Löw et al. 2012 E2 (low-microfacet, 2 material(s))" in section
    ngan = md.split("## Published fits (Ngan et al. 2005)")[1].split("\n## ")[0]
    assert "Ngan et al. 2005 (cook-torrance, 2 material(s))" in ngan  # Ngan's sets of models not in the run
    assert (out / "figures" / "published_after_ngan.png").is_file()
    assert "figures/published_after_ngan.png" in section
    # the conclusions count the cases from the same table
    later = res["table"].later
    assert f"of {sum(1 for _ in later)} (material, model, metric) cases" in md


def test_a_set_without_a_stated_metric_is_scored_both_ways():
    """Bagher et al. 2012 do not state the error they minimised: their set is compared under the Ngan error (with
    our Ngan fit) and under E2 (with our E2-objective fit); a case where ours is higher is listed with a reason."""
    from brdffit.report.table import Table, later_above, later_comparison, later_groups

    sgd = get_model("sgd")
    params = {k: np.asarray(v).tolist() for k, v in sgd.defaults().items()}
    t = Table(["a", "b"], {"a": "metal", "b": "paint"}, ["sgd"])
    for mat, (ngan, e2_fit) in {"a": (0.10, 0.04), "b": (0.20, 0.12)}.items():
        rec = {"params": params, "converged": True, "at_bound": [], "iterations": 9}
        t.records[(mat, "sgd")], t.e2_records[(mat, "sgd")] = rec, rec
        t.ngan[(mat, "sgd")], t.e2[(mat, "sgd")], t.e2_fit[(mat, "sgd")] = ngan, 0.9, e2_fit
        t.later[(mat, "sgd", "Bagher et al. 2012")] = {"metric": None, "ngan": 0.15, "e2": 0.10, "params": params,
                                                        "where": "bagher_sgd.fit:3"}
    bagher = ("Bagher et al. 2012", "sgd", None)
    assert later_groups(t) == [bagher + ("ngan",), bagher + ("low-e2",)]
    rows = {r["metric"]: r for r in later_comparison(t)}
    assert rows["ngan"]["n"] == rows["low-e2"]["n"] == 2
    assert rows["ngan"]["median_ours"] == pytest.approx(0.15) and rows["ngan"]["worse"] == 1
    assert rows["low-e2"]["median_ours"] == pytest.approx(0.08) and rows["low-e2"]["worse"] == 1
    above = later_above(t)
    assert [(r["material"], r["metric"]) for r in above] == [("b", "ngan"), ("b", "low-e2")]
    assert above[0]["excess"] == pytest.approx(0.2 / 0.15 - 1) and above[0]["why"]
