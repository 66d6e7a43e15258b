"""`brdffit report` with an anisotropic target beside an isotropic one (quick fits, no renders): each material's
row is scored on its own set (the 4-D standard set for the brushed target, the isotropic standard set for gold,
anisotropic models' fits included), errors.csv says which, and the report has the anisotropy table and the
φh slice and two-plane lobes of the brushed target."""

from __future__ import annotations

import csv
import json

import jax.numpy as jnp
import pytest

from brdffit import metrics, report
from brdffit.data.sources import load_materials
from brdffit.measure import standard_set
from brdffit.measure_aniso import anisotropic_set
from brdffit.models import get_model
from brdffit.report.scoring import scored_on_standard_set

MATERIALS = ["synthetic:brushed-aluminium", "synthetic:gold"]
MODELS = ["ggx", "ggx-aniso"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("report-aniso")
    res = report.build_report(MATERIALS, out, models=MODELS, render=False, quick=True,
                              show=["brushed-aluminium", "gold"])
    return out, res


def test_each_row_is_scored_on_its_materials_set(built):
    out, _ = built
    recs = {(r["material"], r["model"]): r for r in map(json.loads, (out / "params.jsonl").read_text().splitlines())}
    with open(out / "errors.csv", newline="", encoding="utf-8") as fh:
        rows = {r["material"]: r for r in csv.DictReader(fh)}
    assert rows["brushed-aluminium"]["set"] == "4-D standard" and rows["gold"]["set"] == "standard"
    for name, mset in (("brushed-aluminium", anisotropic_set("standard")), ("gold", standard_set())):
        mat = load_materials(f"synthetic:{name}")[0]
        data = jnp.asarray(mat.sample(mset))
        for m in MODELS:
            model = get_model(m)
            f = model.eval(model.params_from(recs[(name, m)]["params"]), mset.wi, mset.wo)
            assert float(rows[name][f"ngan:{m}"]) == pytest.approx(float(metrics.ngan_error(f, data, mset)), rel=1e-9)
            assert float(rows[name][f"e2:{m}"]) == pytest.approx(float(metrics.low_e2(f, data, mset)), rel=1e-9)
    # the anisotropic model's fit to gold was made on the 4-D sets (pair_config): its record is not its
    # isotropic-set error, and the report did not take it as one
    assert recs[("gold", "ggx-aniso")]["settings"]["config"]["anisotropic"]
    assert not scored_on_standard_set(recs[("gold", "ggx-aniso")])


def test_scored_on_standard_set_knows_the_set_kind():
    cfg = {"full_stride": [1, 1, 1], "metric": "ngan", "anisotropic": False}
    iso = {"error": 0.1, "e2": 0.2, "settings": {"config": cfg}}
    four = {"error": 0.1, "e2": 0.2, "settings": {"config": dict(cfg, anisotropic=True, full_resolution="standard")}}
    coarse = {"error": 0.1, "e2": 0.2, "settings": {"config": dict(cfg, anisotropic=True, full_resolution="coarse")}}
    assert scored_on_standard_set(iso) and not scored_on_standard_set(iso, anisotropic=True)
    assert scored_on_standard_set(four, anisotropic=True) and not scored_on_standard_set(four)
    assert not scored_on_standard_set(coarse, anisotropic=True)
    listed = {"error": 0.1, "e2": 0.2, "settings": {"config": dict(cfg, anisotropic=True,
                                                                    full_resolution=[32, 24, 32, 64])}}
    assert scored_on_standard_set(listed, anisotropic=True)


def test_anisotropy_table_figures_and_text(built):
    out, res = built
    table = res["table"]
    md = (out / "index.md").read_text(encoding="utf-8")
    assert "## Anisotropic models and targets" in md
    ratio = table.ngan[("brushed-aluminium", "ggx")] / table.ngan[("brushed-aluminium", "ggx-aniso")]
    assert ratio > 2
    assert f"{ratio:.3g}×" in md  # the table's ratio, computed from errors.csv's numbers
    gold = table.ngan[("gold", "ggx-aniso")] / table.ngan[("gold", "ggx")]
    assert gold == pytest.approx(1.0, abs=0.01)  # an isotropic target: the sibling's error
    assert "isotropic sibling" in md and "4-D standard set" in md
    figs = {p.name for p in res["figures"]}
    assert "phi_slice_brushed-aluminium.png" in figs and "phi_slice_gold.png" not in figs
    assert "lobes_brushed-aluminium.png" in figs
    assert "in the planes along (φ = 0°) and across (φ = 90°) the tangent" in md
    assert "| set |" in md  # the all-errors table names each row's set
    assert "1 are anisotropic models' fits to isotropic materials" in md  # gold's ggx-aniso, in the recomputation note
    assert ("4-D sets: coarse resolution (12 × 8 × 12 × 24 bins), full resolution “coarse” (16 × 12 × 16 × 32 bins)"
            in md)  # --quick's


def test_default_models_grow_the_anisotropic_ones_for_anisotropic_data():
    iso, aniso = report.build.default_models(), report.build.default_models(anisotropic=True)
    extra = [m for m in aniso if m not in iso]
    assert extra and all(get_model(m).anisotropic for m in extra)
    assert not any(get_model(m).anisotropic for m in iso)


def test_default_in_the_model_list_follows_the_data():
    from brdffit.report.build import default_models, expand_models

    iso, brushed = load_materials("synthetic:gold"), load_materials("synthetic:brushed-aluminium")
    assert expand_models(None, iso) == default_models()
    assert expand_models(["default", "ggx-aniso"], iso) == default_models() + ["ggx-aniso"]
    got = expand_models(["ggx", "default"], brushed)
    assert got[0] == "ggx" and sorted(got) == sorted(default_models(anisotropic=True))
