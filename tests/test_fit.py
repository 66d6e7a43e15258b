"""The fitting engine: exact NNLS, parameter recovery on the standard set, NaN handling, bounds, sharding."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize

from brdffit import metrics
from brdffit.errors import FitError
from brdffit.fit import FitConfig, fit_arrays
from brdffit.fit.varpro import nnls_small
from brdffit.measure import measurement_set
from brdffit.models import get_model

FULL = measurement_set(1)  # the standard set (docs/metric.md)
COARSE = measurement_set(FitConfig().coarse_stride)


# ------------------------------------------------------------------------------------------------ NNLS


def test_nnls_small_matches_scipy():
    rng = np.random.default_rng(0)
    for k in (1, 2, 3):
        for _ in range(50):
            a = rng.normal(size=(20, k))
            b = rng.normal(size=20) + (a @ rng.normal(size=k))
            x_ref, _ = scipy.optimize.nnls(a, b)
            x, cost = nnls_small(jnp.asarray(a.T @ a)[None], jnp.asarray(a.T @ b)[None])
            np.testing.assert_allclose(np.asarray(x[0]), x_ref, atol=1e-9)
            np.testing.assert_allclose(float(cost[0]), x_ref @ a.T @ a @ x_ref - 2 * b @ a @ x_ref, atol=1e-9)
            assert np.all(np.asarray(x) >= 0)


# -------------------------------------------------------------------------------------------- recovery

# Recovery of every fittable model's own data is registry-wide (tests/test_registry.py, on the (1, 2, 2) set).
# Here: the production configuration (FitConfig(), polish on the full standard set) on one model.


def test_recovers_known_params_on_the_standard_set():
    """GGX data at 3 random parameter sets, the default FitConfig (full standard set): error < 1e-6 of the
    data's RMS and every param within 1e-3 relative."""
    model = get_model("ggx")
    rng = np.random.default_rng(7)
    truths = [
        {"kd": rng.uniform(0.02, 0.5, 3), "ks": rng.uniform(0.05, 1.0, 3), "alpha": rng.uniform(0.03, 0.6),
         "f0": rng.uniform(0.02, 0.9)}
        for _ in range(3)
    ]
    data_f = np.stack([np.asarray(model.eval(model.params_from(t), FULL.wi, FULL.wo)) for t in truths])
    data_c = np.stack([np.asarray(model.eval(model.params_from(t), COARSE.wi, COARSE.wo)) for t in truths])
    rows = fit_arrays("ggx", data_c, data_f, COARSE, FULL, FitConfig())
    for truth, row, data in zip(truths, rows, data_f, strict=True):
        rms = float(metrics.ngan_error(jnp.zeros_like(data), jnp.asarray(data), FULL))
        assert row["error"] / rms < 1e-6, (truth, row)
        assert row["converged"], row
        for n in ("kd", "ks", "alpha", "f0"):
            np.testing.assert_allclose(row["params"][n], truth[n], rtol=1e-3, atol=1e-6, err_msg=f"{n}: {row}")


# --------------------------------------------------------------------------------- invalid data, bounds


def _ward_data(mset, **kw):
    model = get_model("ward")
    p = model.params_from({"kd": [0.2, 0.3, 0.4], "ks": [0.3, 0.2, 0.1], "alpha": 0.15, **kw})
    return np.asarray(model.eval(p, mset.wi, mset.wo))


SMALL = measurement_set((2, 3, 6))
SMALL_C = measurement_set((3, 6, 12))
SMALL_CFG = FitConfig(full_stride=(2, 3, 6), coarse_stride=(3, 6, 12))


def test_nan_and_negative_bins_are_dropped_not_propagated():
    clean_f, clean_c = _ward_data(SMALL), _ward_data(SMALL_C)
    dirty_f, dirty_c = clean_f.copy(), clean_c.copy()
    rng = np.random.default_rng(1)
    for d in (dirty_f, dirty_c):
        bad = rng.random(d.shape[0]) < 0.1
        d[bad, rng.integers(0, 3)] = np.nan
        d[rng.random(d.shape[0]) < 0.05, 1] = -1.0  # MERL's "unmeasured" marker
        # garbage where invalid must not matter
    row = fit_arrays("ward", dirty_c[None], dirty_f[None], SMALL_C, SMALL, SMALL_CFG)[0]
    assert np.isfinite(row["error"]) and row["error"] < 1e-8
    np.testing.assert_allclose(row["params"]["alpha"], 0.15, rtol=1e-6)


def test_all_invalid_data_is_an_error():
    bad = np.full((1, SMALL.size, 3), np.nan)
    with pytest.raises(FitError, match="every bin"):
        fit_arrays("ward", np.full((1, SMALL_C.size, 3), np.nan), bad, SMALL_C, SMALL, SMALL_CFG)


def test_bound_hit_is_reported():
    """A Fresnel F0 that wants to exceed 1 (data with a constant-reflectance lobe) ends on the bound, says
    so, and still converges (the projected active-set LM stops on the bound)."""
    model = get_model("ggx")
    p = model.params_from({"kd": [0.1, 0.1, 0.1], "ks": [0.5, 0.4, 0.3], "alpha": 0.2, "f0": 1.0})
    data_f = np.asarray(model.eval(p, SMALL.wi, SMALL.wo))[None]
    data_c = np.asarray(model.eval(p, SMALL_C.wi, SMALL_C.wo))[None]
    row = fit_arrays("ggx", data_c, data_f, SMALL_C, SMALL, SMALL_CFG)[0]
    assert row["at_bound"] == ["f0"] and any("at bound" in n for n in row["notes"])
    assert row["converged"] and row["iterations"] < 60
    np.testing.assert_allclose(row["params"]["alpha"], 0.2, rtol=1e-6)


def test_two_lobe_ggx_recovers_and_orders_lobes():
    model = get_model("ggx2")
    truth = {
        "kd": [0.05, 0.1, 0.2],
        "ks": [0.6, 0.5, 0.4],
        "ks2": [0.2, 0.2, 0.3],
        "alpha": 0.3,
        "alpha2": 0.05,
        "f0": 0.3,
    }
    p = model.params_from(truth)
    data_f = np.asarray(model.eval(p, SMALL.wi, SMALL.wo))[None]
    data_c = np.asarray(model.eval(p, SMALL_C.wi, SMALL_C.wo))[None]
    row = fit_arrays("ggx2", data_c, data_f, SMALL_C, SMALL, SMALL_CFG)[0]
    assert row["error"] < 1e-7
    # reported with the sharper lobe first
    np.testing.assert_allclose([row["params"]["alpha"], row["params"]["alpha2"]], [0.05, 0.3], rtol=1e-4)
    np.testing.assert_allclose(row["params"]["ks"], truth["ks2"], rtol=1e-3)


def test_non_linear_model_is_refused():
    with pytest.raises(FitError, match="has no fit space"):
        fit_arrays("disney", np.zeros((1, SMALL_C.size, 3)), np.ones((1, SMALL.size, 3)), SMALL_C, SMALL, SMALL_CFG)


def test_low_e2_objective_refines_from_ngan_optimum():
    """--metric low-e2 lowers Löw's E2 below the Ngan-optimal fit's E2 on data outside the model family."""
    from brdffit.data.synthetic import evaluator

    ev = evaluator("two-lobe-plastic")
    data_f, data_c = np.asarray(ev(SMALL.wi, SMALL.wo))[None], np.asarray(ev(SMALL_C.wi, SMALL_C.wo))[None]
    ngan = fit_arrays("ggx", data_c, data_f, SMALL_C, SMALL, SMALL_CFG)[0]
    low = fit_arrays("ggx", data_c, data_f, SMALL_C, SMALL, dataclasses.replace(SMALL_CFG, metric="low-e2"))[0]
    model = get_model("ggx")

    def e2(row):
        f = model.eval(model.params_from(row["params"]), SMALL.wi, SMALL.wo)
        return float(metrics.low_e2(f, jnp.asarray(data_f[0]), SMALL))

    assert e2(low) < e2(ngan)
    assert low["error"] >= ngan["error"] * (1 - 1e-9)  # and the Ngan error can only get worse
    assert "minimised low-e2" in low["notes"]
    # started from that Ngan fit, the E2 stage alone gives the same fit (the Ngan stage is not made again)
    e2cfg = dataclasses.replace(SMALL_CFG, metric="low-e2")
    again = fit_arrays("ggx", data_c, data_f, SMALL_C, SMALL, e2cfg, ngan_params=[ngan["params"]])[0]
    assert again["params"] == low["params"] and again["e2"] == low["e2"]
    assert again["iterations"] == low["iterations"] - ngan["iterations"]
    with pytest.raises(FitError, match="one Ngan fit per material"):
        fit_arrays("ggx", data_c, data_f, SMALL_C, SMALL, SMALL_CFG, ngan_params=[ngan["params"]])


def test_e2_fits_start_from_ngan_fits_made_with_the_same_settings(tmp_path):
    """`run_fits(..., ngan_fits=FILE)` (the report's E2 fits): a pair whose Ngan fit in FILE was made with the same
    settings gets the same record as a fit from scratch, with the Ngan fit's iterations added; a Ngan fit made
    with other settings, or of a reparametrised space (Lafortune's ψ), is not used."""
    from brdffit.batch import _latest_records, _ngan_starts, run_fits
    from brdffit.data.sources import load_materials
    from brdffit.fit.space import coordinates_of

    e2cfg = dataclasses.replace(SMALL_CFG, metric="low-e2")
    spec = ["synthetic:chalk"]
    ngan = run_fits(spec, ["ggx"], tmp_path / "ngan.jsonl", config=SMALL_CFG)[0]
    started = run_fits(spec, ["ggx"], tmp_path / "a.jsonl", config=e2cfg, ngan_fits=tmp_path / "ngan.jsonl")[0]
    scratch = run_fits(spec, ["ggx"], tmp_path / "b.jsonl", config=e2cfg)[0]
    for key in ("params", "error", "e2", "iterations", "converged", "notes"):
        assert started[key] == scratch[key], key
    assert started["iterations"] > ngan["iterations"]
    mats = load_materials(spec)
    records = _latest_records(tmp_path / "ngan.jsonl")
    assert set(_ngan_starts(records, "ggx", e2cfg, mats)) == {"chalk"}
    other = dataclasses.replace(e2cfg, max_steps=e2cfg.max_steps + 1)
    assert _ngan_starts(records, "ggx", other, mats) == {}
    assert _ngan_starts(records, "ggx", SMALL_CFG, mats) == {}  # not an E2 fit
    assert _latest_records(tmp_path / "none.jsonl") == {} and _latest_records(None) == {}
    lafortune = get_model("lafortune")
    assert coordinates_of(lafortune.fit_space(), lafortune.defaults()) is None
    sgd = get_model("sgd")
    u = coordinates_of(sgd.fit_space(), {k: np.asarray(v).tolist() for k, v in sgd.defaults().items()})
    assert u.shape == (24,) and np.all((u >= 0) & (u <= 1))


def test_low_e2_has_starts_of_its_own(nbrdf_dir, published_dir):
    """The E2 stage's own starts (`engine.E2_STARTS`) reach the E2 basin of Löw's published fit where the
    refinement from the Ngan optimum stays in another one: specular-white-phenolic, low-microfacet, whose Ngan
    optimum has η at its bound of 100 and Löw's E2 fit η ≈ 1.43. On this subset our E2 is 0.0072 against the
    published 0.0094; the refinement from the Ngan optimum alone (E2_STARTS = 0, as before) gave 0.0128 at η = 100
    (measured; not re-run here, a second compilation of the fit)."""
    from brdffit.data.published import load_published
    from brdffit.data.sources import load_materials

    cfg = FitConfig(full_stride=(1, 2, 4), coarse_stride=(2, 4, 8), metric="low-e2")
    full, coarse = measurement_set(cfg.full_stride), measurement_set(cfg.coarse_stride)
    mat = load_materials([str(nbrdf_dir / "specular-white-phenolic.h5")])[0]
    data_f, data_c = np.asarray(mat.sample(full))[None], np.asarray(mat.sample(coarse))[None]
    model = get_model("low-microfacet")

    def e2(params):
        f = model.eval(model.params_from(params), full.wi, full.wo)
        return float(metrics.low_e2(f, jnp.asarray(data_f[0]), full))

    published = load_published(published_dir).by_metric["low-e2"][("specular-white-phenolic", "low-microfacet")]
    ours = fit_arrays("low-microfacet", data_c, data_f, coarse, full, cfg)[0]
    assert published["eta"] < 5 and ours["params"]["eta"] < 5  # the published fit's basin, not η's bound
    assert e2(ours["params"]) < 0.9 * e2(published)
    np.testing.assert_allclose(ours["e2"], e2(ours["params"]), rtol=1e-10)


# ------------------------------------------------------------------------------------------- sharding

SHARD_SCRIPT = textwrap.dedent(
    """
    import json, jax, numpy as np
    import brdffit
    brdffit.enable_x64()  # before any array: the fitter runs in float64 (fit_arrays refuses otherwise)
    from brdffit.fit import FitConfig, fit_arrays
    from brdffit.measure import measurement_set
    from brdffit.models import get_model
    cfg = FitConfig(full_stride=(2, 3, 6), coarse_stride=(3, 6, 12))
    full, coarse = measurement_set(cfg.full_stride), measurement_set(cfg.coarse_stride)
    m = get_model("ward")
    ps = [m.params_from({"kd": [0.2, 0.3, 0.4], "ks": [0.3, 0.2, 0.1], "alpha": a}) for a in (0.1, 0.2, 0.3)]
    df = np.stack([np.asarray(m.eval(p, full.wi, full.wo)) for p in ps])
    dc = np.stack([np.asarray(m.eval(p, coarse.wi, coarse.wo)) for p in ps])
    rows = fit_arrays("ward", dc, df, coarse, full, cfg)
    print(json.dumps({"devices": len(jax.devices()), "alpha": [r["params"]["alpha"] for r in rows]}))
    """
)


def test_batch_shards_across_devices():
    """The material axis is sharded across all JAX devices (2 forced host devices, 3 materials → padded)."""
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2", "JAX_PLATFORMS": "cpu"}
    out = subprocess.run([sys.executable, "-c", SHARD_SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["devices"] == 2
    np.testing.assert_allclose(res["alpha"], [0.1, 0.2, 0.3], rtol=1e-6)


def test_starts_take_one_point_per_grid_basin_first():
    """The LM starts are the grid's local minima by cost, then the rest by cost: two basins on a 5×5 grid
    give both minima before the best point's neighbours."""
    from brdffit.fit.space import start_order as _start_order

    x, y = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    costs = np.minimum((x - 1) ** 2 + (y - 1) ** 2, 0.5 + (x - 4) ** 2 + (y - 3) ** 2).astype(float).ravel()
    order = np.asarray(_start_order(jnp.asarray(costs), 2))
    assert list(order[:2]) == [1 * 5 + 1, 4 * 5 + 3]  # the global minimum, then the other basin's
    assert sorted(order.tolist()) == list(range(25))
    rest = costs[order[2:]]
    assert np.all(np.diff(rest) >= 0)
