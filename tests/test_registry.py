"""Every registered model, from one list — the registry — so that registering a model is what tests it
(the pattern of optimistix's tests/helpers.py: every solver against every problem).

For each model: reciprocity (where flagged), positivity and zero below the horizon; finite values and
derivatives at every parameter's bounds and at grazing angles; the white furnace (directional albedo ≤ 1) for
the models that promise energy conservation; and, for every fittable model, recovery of its own noise-free
data from random parameters inside its identifiable ranges. `test_throwaway_model_end_to_end` registers a
model defined only in this file and shows it listed, fitted, rendered, checked and reported with no other edit.
"""

from __future__ import annotations

import io
import json
import zlib
from contextlib import redirect_stdout
from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import albedos, box_params, dirs, draw_identifiable, fittable, random_pairs, registered

import brdffit.models.microfacet as mf
from brdffit import metrics
from brdffit.fit import FitConfig, config_sets, fit_arrays
from brdffit.fit.space import coordinates, step_work
from brdffit.models import REGISTRY, LinearModel, Param, get_model, linear_model, register, unregister

# a spread of the composable microfacet family joins the registry: every NDF, every G, every Fresnel
for _name in dict.fromkeys(
    [f"microfacet:{n}:smith-correlated:schlick" for n in mf.NDF_CHOICES]
    + [f"microfacet:ggx:{g}:schlick" for g in mf.SHADOWING_CHOICES]
    + [f"microfacet:ggx:smith-correlated:{f}" for f in mf.FRESNEL_CHOICES]
    + [f"microfacet:{n}:smith-separable:none" for n in ("ggx", "beckmann")]
    + ["microfacet:beckmann:smith-separable:conductor", "microfacet:gtr:kelemen:none"]
):
    get_model(_name)

MODELS = registered()
FITTABLE = fittable()
THETA_I = np.radians([0.0, 30.0, 60.0, 80.0, 89.0])
# Noise-free data of the model itself determine its params on any set with enough bins, so the models whose LM
# step costs most are recovered on sparser sets (which tests the fitter just as well): the work of a step is
# about the lobe's cost per bin (`Model.eval_cost`: He's series, a numerical Λ) times (coordinates + 1).
RECOVERY_CFG = FitConfig(full_stride=(1, 2, 2), coarse_stride=(1, 4, 8))
SPARSE_RECOVERY_CFG = FitConfig(full_stride=(2, 4, 8), coarse_stride=(3, 8, 16))  # work ≥ 8
SPARSEST_RECOVERY_CFG = FitConfig(full_stride=(3, 6, 12), coarse_stride=(4, 12, 24))  # work ≥ 30


# anisotropic models: the 4-D sets (brdffit.measure_aniso), the polish on the coarse one (66k bins; a sparser one
# measured no faster for student-t-aniso, whose 80 s are mostly compilation)
ANISO_RECOVERY_CFG = FitConfig(anisotropic=True, coarse_resolution=(12, 8, 12, 24), full_resolution="coarse")


def recovery_config(model) -> FitConfig:
    """The sets a model's recovery runs on (above), and for the costliest models (work ≥ 30) no polish: their
    coarse LM runs reach the noise-free optimum themselves (error < 1e-6 of the RMS, asserted on the full set),
    and the polish is the same LM on another set, which every cheaper model's recovery runs — compiling it
    costs these tests 9–29 s each in the full suite (student-t 48 → 39 s, epd 79 → 64,
    student-t-aniso 67 → 38; student-t alone 42 → 27 s). He (work 20 since its measured `eval_cost` of 5) is
    recovered on the sparse sets with its polish, the path the report fits it by. SGD keeps it: without
    it one of its draws ends at an error of 5.7e-5, not converged after 347 coarse steps in the valley of its
    fitted G1's params; the polish is what finishes them."""
    work = step_work(model)
    if model.anisotropic:
        cfg = ANISO_RECOVERY_CFG
    else:
        cfg = RECOVERY_CFG if work < 8 else SPARSE_RECOVERY_CFG if work < 30 else SPARSEST_RECOVERY_CFG
    if work >= 30 and not model.fit_space().separable:
        cfg = replace(cfg, polish=False)
    return cfg


def _seed(name: str) -> int:
    return zlib.crc32(name.encode())


# ------------------------------------------------------------------------- checks (one model at a time)


def check_reciprocity_positivity_horizon(model):
    rng = np.random.default_rng(_seed(model.name))
    p = box_params(model, 0.0)
    for q in model.params:  # random values inside the bounds, each param's box axis
        p[q.name] = box_params(model, float(rng.uniform(0.1, 0.9)))[q.name]
    wi, wo = random_pairs(300, seed=11)
    ev = jax.jit(model.eval)
    f = np.asarray(ev(p, jnp.asarray(wi), jnp.asarray(wo)))
    g = np.asarray(ev(p, jnp.asarray(wo), jnp.asarray(wi)))
    assert f.shape == (300, 3)
    assert np.all(np.isfinite(f)) and np.all(f >= 0), model.name
    assert np.max(f) > 0, model.name
    if model.reciprocal:
        np.testing.assert_allclose(f, g, rtol=1e-10, atol=1e-300, err_msg=model.name)
    flip = np.array([1.0, 1.0, -1.0])
    for a, b in ((wi * flip, wo), (wi, wo * flip), (wi * flip, wo * flip)):
        assert np.all(np.asarray(ev(p, jnp.asarray(a), jnp.asarray(b))) == 0.0), model.name
    # in the horizon plane (300 pairs, the shape of the calls above: the same compiled program)
    hz = dirs(np.zeros(300), np.arange(300.0))
    assert np.all(np.asarray(ev(p, jnp.asarray(hz), jnp.asarray(wo))) == 0.0), model.name


def check_finite_at_bounds(model):
    """Each param at its lower and at its upper bound (the others at their defaults), at random and grazing
    directions: values finite and ≥ 0, and the Jacobian with respect to every param finite."""
    wi, wo = random_pairs(48, seed=9)
    extra = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 1e-9], [0.8, 0.0, 0.6]])
    wi = jnp.asarray(np.concatenate([wi, extra]))
    wo = jnp.asarray(np.concatenate([wo, extra * np.array([-1, 1, 1])]))
    defaults = model.defaults()
    settings = []
    for q in model.params:
        for u in (0.0, 1.0):
            settings.append(dict(defaults, **{q.name: box_params(model, u)[q.name]}))
    stacked = {k: jnp.stack([s[k] for s in settings]) for k in defaults}
    fn = lambda p: model.eval(p, wi, wo)  # noqa: E731
    f, jac = jax.jit(jax.vmap(lambda p: (fn(p), jax.jacfwd(fn)(p))))(stacked)  # one program for both
    assert np.all(np.isfinite(f)) and np.all(np.asarray(f) >= 0), model.name
    for name, d in jac.items():
        bad = ~np.isfinite(np.asarray(d))
        assert not bad.any(), f"{model.name}: d f/d {name} not finite at setting(s) " + str(
            sorted({i for i in np.nonzero(bad)[0]})
        )


def check_white_furnace(model):
    """Directional albedo ≤ 1 (quadrature tolerance 1e-3) at θi up to 89°, each shape param swept over its
    box axis, for the lobes at unit albedo and the diffuse term alone, with the model's `furnace_params`."""
    assert model.energy_conserving
    albedo_names = set(model.albedo_names) if isinstance(model, LinearModel) else set()
    base = model.params_from(dict(model.furnace_params))
    parts = []
    if isinstance(model, LinearModel):
        if model.has_lobe:
            parts.append({n: (1.0 if n != "kd" else 0.0) for n in albedo_names})
        if model.diffuse:
            parts.append({n: (1.0 if n == "kd" else 0.0) for n in albedo_names})
    else:
        parts.append({})
    fixed = {n for n, _ in model.furnace_params} | albedo_names
    sweep = [q for q in model.params if q.name not in fixed]
    us = (0.02, 0.5, 0.98) if model.eval_cost >= 5 else (0.02, 0.35, 0.65, 0.98)  # a numerical Λ: 3 points
    a = []
    for part in parts:
        # an anisotropic lobe: quadrature in its stretched slope space (a narrow ridge defeats a (θo, φo) grid)
        half = model.roughness_axes is not None and any(v > 0 for k, v in part.items() if k != "kd")
        configs = []
        for q in sweep or [None]:
            for u in us if q is not None else (0.5,):
                p = dict(base, **{k: jnp.full(model.param(k).shape, v) for k, v in part.items()})
                if q is not None:
                    p[q.name] = box_params(model, u)[q.name]
                if half:
                    width = tuple(max(w, 1e-3) for w in model.roughness_axes(p))
                else:
                    width = model.sampling_roughness(p) if model.sampling_roughness is not None else 0.5
                    width = max(width, 1e-3)
                configs += [(p, t, width) for t in THETA_I]
        a.append(albedos(model, configs, n=10 if model.eval_cost >= 5 else 14, half=half))  # 10 nodes: < 1e-4
    a = np.concatenate(a)
    assert np.all(a <= 1.0 + 1e-3), f"{model.name}: albedo up to {a.max():.4f}"
    assert np.all(a > 0), model.name


def check_recovery(model, seeds=3, config=None):
    """Noise-free data from the model at random identifiable params: the fit's error < 1e-6 of the data's RMS,
    converged, and the fit coordinates' model params back to 1e-3 relative (on `config`'s sets, default
    `recovery_config`)."""
    cfg = recovery_config(model) if config is None else config
    coarse, full = config_sets(cfg)
    rng = np.random.default_rng(_seed(model.name))
    truths = [draw_identifiable(model, rng) for _ in range(seeds)]
    ev = jax.jit(model.eval)  # one compilation per set, not one per op
    data_f = np.stack([np.asarray(ev(model.params_from(t), full.wi, full.wo)) for t in truths])
    data_c = np.stack([np.asarray(ev(model.params_from(t), coarse.wi, coarse.wo)) for t in truths])
    rows = fit_arrays(model.name, data_c, data_f, coarse, full, cfg)
    space = model.fit_space()
    listed = {name for name, _, _ in space.identifiable}
    checked = {
        n for p, _ in coordinates(space) if (not listed or p.name in listed) and p.name not in space.jointly_determined
        for n in space.model_params_of(p.name)
    }
    for truth, row, data in zip(truths, rows, data_f, strict=True):
        rms = float(metrics.ngan_error(jnp.zeros_like(data), jnp.asarray(data), full))
        if space.degenerate:  # declared by the model: a near-flat valley, the fit gets close but not exact
            assert row["error"] / rms < 1e-2, (model.name, space.degenerate, truth, row)
            continue
        assert row["error"] / rms < 1e-6, (model.name, truth, row)
        assert row["converged"], row
        for n in sorted(checked | set(model.albedo_names)):
            np.testing.assert_allclose(row["params"][n], truth[n], rtol=1e-3, atol=1e-6, err_msg=f"{n}: {row}")


# ------------------------------------------------------------------------------ every registered model


@pytest.mark.parametrize("name", MODELS)
def test_reciprocity_positivity_horizon(name):
    check_reciprocity_positivity_horizon(get_model(name))


@pytest.mark.parametrize("name", MODELS)
def test_finite_values_and_derivatives_at_bounds(name):
    check_finite_at_bounds(get_model(name))


@pytest.mark.parametrize("name", [n for n in MODELS if REGISTRY[n].energy_conserving])
def test_white_furnace(name):
    check_white_furnace(get_model(name))


def check_renders(model):
    """The model at its default params renders a small sphere (float32 tracer) to finite, non-negative
    radiance that is not all black — the renderer traces every registered model (docs/rendering.md)."""
    from brdffit.render.presets import sphere_camera, sphere_scene
    from brdffit.render.scene import from_model
    from brdffit.render.trace import Renderer

    surface = from_model(model)
    # one point light: the smallest shading program (compilation is the whole cost of this test)
    img = Renderer(sphere_scene(surface, "point"), sphere_camera(), 8, 8).render(1)
    assert np.all(np.isfinite(img)) and np.all(img >= 0) and img.max() > 0, model.name


@pytest.mark.parametrize("name", MODELS)
def test_renders(name):
    check_renders(get_model(name))


@pytest.mark.parametrize("name", FITTABLE)
def test_recovers_its_own_data(name):
    check_recovery(get_model(name))


def test_every_model_is_listed_with_its_parameters():
    from brdffit.cli import main

    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["models"]) == 0
    text = out.getvalue()
    for name in MODELS:
        if not name.startswith("microfacet:"):  # the family is listed by its pattern
            assert name in text, name
        for p in REGISTRY[name].params:
            assert p.name in text


def test_registry_lists_are_the_registry():
    """Nothing is hand-listed here: the parametrized names are exactly the registered ones."""
    assert {n for n in REGISTRY if ":" not in n} <= set(MODELS)  # family members may join at run time
    assert set(FITTABLE) == {n for n, m in REGISTRY.items() if isinstance(m, LinearModel) or m.space is not None}
    assert "gltf-pbr" in FITTABLE  # a plain model with a space over all its params (brdffit.fit.direct)
    for name in ("ggx", "he", "lafortune", "ggx2", "disney", "oren-nayar"):
        assert name in MODELS


# ---------------------------------------------------------------- a model added in one file, end to end


def _throwaway_lobe(p, wi, wo):
    """A normalised Blinn-type lobe (n + 2)/(2π) (h·n)^n — written here, registered only by this test."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    h = wi + wo
    h = h / jnp.maximum(jnp.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
    c = jnp.where(m, jnp.clip(h[..., 2], 1e-300, 1.0), 1.0)
    v = (p["n"] + 2.0) / (2.0 * jnp.pi) * jnp.exp(p["n"] * jnp.log(c))
    return jnp.broadcast_to(jnp.where(m, v, 0.0)[..., None], v.shape + (3,))


def test_throwaway_model_end_to_end(tmp_path):
    name = "throwaway-test-lobe"
    model = linear_model(
        name,
        (Param("n", 1.0, 1e4, 30.0, doc="exponent"),),
        _throwaway_lobe,
        "test-only lobe: kd/π + ks (n+2)/(2π) cos^n θh",
        identifiable=(("n", 5.0, 1000.0),),
        fitted=False,
        sampling_roughness=lambda p: float(np.sqrt(2.0 / (float(np.mean(p["n"])) + 2.0))),
    )
    register(model)
    try:
        assert name in registered() and name in fittable()
        # listed
        from brdffit.cli import main

        out = io.StringIO()
        with redirect_stdout(out):
            assert main(["models"]) == 0
        assert name in out.getvalue()
        # tested by the registry-wide checks
        check_reciprocity_positivity_horizon(model)
        check_finite_at_bounds(model)
        from brdffit.report.build import quick_config

        # on the quick sets with one material: the fit below and the report's reuse this compiled program
        check_recovery(model, seeds=1, config=quick_config())
        # fitted through the public entry point, to a synthetic target
        from brdffit.data.sources import load_materials
        from brdffit.fit import fit_material

        mat = load_materials("synthetic:chalk")[0]
        res = fit_material(mat, name, quick_config())  # the report below (quick) reuses this compiled fit
        assert np.isfinite(res.error) and res.model == name
        # rendered
        from brdffit.render.presets import sphere_camera, sphere_scene
        from brdffit.render.scene import from_result
        from brdffit.render.trace import Renderer

        surface = from_result(res.to_json())
        img = Renderer(sphere_scene(surface), sphere_camera(), 16, 16).render(2)
        assert img.shape == (16, 16, 3) and np.all(np.isfinite(img)) and img.max() > 0
        # reported
        from brdffit.report import build_report

        rep = build_report(["synthetic:chalk"], tmp_path / "report", models=[name], render=False, quick=True)
        header = open(rep["errors_csv"]).readline()
        assert f"ngan:{name}" in header
        line = json.loads(open(rep["params"]).readline())
        assert line["model"] == name
    finally:
        unregister(name)
    assert name not in REGISTRY
