"""`brdffit fit` on anisotropic targets and models: the 4-D sets chosen per (material, model) pair."""

from __future__ import annotations

import io

from brdffit.batch import run_fits
from brdffit.cli.main import main
from brdffit.fit import FitConfig
from brdffit.results import read_results

# small 4-D sets: what is tested is the choice of sets, not the fit's precision
SMALL = FitConfig(coarse_resolution=(8, 6, 8, 16), full_resolution=(12, 8, 12, 24))


def test_every_pair_with_an_anisotropic_model_or_material_is_on_the_4d_sets(tmp_path):
    out = tmp_path / "r.jsonl"
    specs = ["synthetic:brushed-aluminium", "synthetic:chalk"]
    recs = run_fits(specs, ["lambert", "ward-aniso"], out, config=SMALL, stream=io.StringIO())
    got = {(r["material"], r["model"]): r["settings"]["config"]["anisotropic"] for r in recs}
    assert got == {
        ("brushed-aluminium", "lambert"): True,  # an isotropic model on an anisotropic target: the 4-D set
        ("brushed-aluminium", "ward-aniso"): True,
        ("chalk", "lambert"): False,  # isotropic on isotropic: the isotropic sets
        ("chalk", "ward-aniso"): True,  # an anisotropic model always sees φh
    }
    err = {(r["material"], r["model"]): r["error"] for r in recs}
    assert err["brushed-aluminium", "ward-aniso"] < 0.5 * err["brushed-aluminium", "lambert"]
    # resuming the mixed file accepts both kinds of settings and has nothing left to do
    again = run_fits(specs, ["lambert", "ward-aniso"], out, config=SMALL, resume=True, stream=io.StringIO())
    assert len(again) == 0 and len(read_results(out)) == 4


def test_the_cli_flag_puts_isotropic_pairs_on_the_4d_sets(tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    assert main(["fit", "synthetic:chalk", "--model", "lambert", "--out", str(out), "--quick", "--anisotropic"]) == 0
    (rec,) = read_results(out)
    cfg = rec["settings"]["config"]
    assert cfg["anisotropic"] is True and cfg["full_resolution"] == "coarse"
    assert rec["error"] > 0 and rec["converged"]


def test_on_an_isotropic_target_the_anisotropic_sibling_equals_the_isotropic_fit():
    """Ward and ward-aniso fitted to the isotropic `gold` on the same 4-D sets: the same error and αx = αy = α."""
    from brdffit.data.sources import load_materials
    from brdffit.fit import fit_material

    cfg = FitConfig(anisotropic=True, coarse_resolution=(8, 6, 8, 16), full_resolution=(12, 8, 12, 24))
    (gold,) = load_materials("synthetic:gold")
    iso = fit_material(gold, "ward", cfg)
    aniso = fit_material(gold, "ward-aniso", cfg)
    assert abs(aniso.error - iso.error) <= 1e-6 * iso.error, (aniso.error, iso.error)
    for axis in ("alpha_x", "alpha_y"):
        assert abs(aniso.params[axis] - iso.params["alpha"]) <= 1e-3 * iso.params["alpha"], (aniso.params, iso.params)
