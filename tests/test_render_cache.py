"""Compiled render passes are shared between surfaces that differ only in params (brdffit.render.trace._PASSES):
every fit of one model, every NBRDF network, synthetic recipes built from the same component models — and a
shared pass renders each surface's own params, exactly as a pass compiled for it alone would."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.data import synthetic
from brdffit.models import get_model
from brdffit.render import compare, trace
from brdffit.render.presets import sphere_camera, sphere_scene
from brdffit.render.scalarize import scalarize
from brdffit.render.scene import from_measured, from_model
from brdffit.render.trace import Renderer
from brdffit.render.vec import V

GGX_A = {"kd": [0.1, 0.2, 0.3], "ks": [0.5, 0.4, 0.3], "alpha": 0.2}
GGX_B = {"kd": [0.4, 0.1, 0.05], "ks": [0.2, 0.2, 0.6], "alpha": 0.45}


def _renderer(surface, size=24):
    return Renderer(sphere_scene(surface, "sun"), sphere_camera(), size, size, seed=3)


def test_scalarize_with_params_as_inputs_equals_the_baked_constants():
    surface = from_model("ggx", GGX_B)
    rng = np.random.default_rng(0)
    wi, wo = (rng.normal(size=(64, 3)) * [1, 1, 0.2] + [0, 0, 1] for _ in range(2))
    wi, wo = (jnp.asarray(w / np.linalg.norm(w, axis=-1, keepdims=True), jnp.float32) for w in (wi, wo))
    # per ray, as the tracer calls it (vmapped over rays: every V component a scalar)
    baked = jax.vmap(lambda a, b: scalarize(surface.brdf, V.of(a), V.of(b)).array())(wi, wo)
    as_inputs = jax.vmap(
        lambda a, b: scalarize(surface.shader, V.of(a), V.of(b), params=surface.params).array()
    )(wi, wo)
    direct = surface.brdf(wi, wo)
    np.testing.assert_allclose(np.asarray(baked), np.asarray(direct), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(np.asarray(as_inputs), np.asarray(baked), rtol=1e-6, atol=1e-8)


def test_two_fits_of_one_model_share_a_compiled_pass_and_each_renders_its_own_params():
    a, b = from_model("ggx", GGX_A), from_model("ggx", GGX_B)
    assert a.shader is b.shader and a.structure() == b.structure()
    ra, rb = _renderer(a), _renderer(b)
    assert ra.structure == rb.structure
    ra.compile(4)
    n_before = len(trace._PASSES)
    assert rb.compile(4) == 0.0  # from the cache
    assert len(trace._PASSES) == n_before
    img_b = rb.render(4)
    trace._PASSES.clear()  # b's pass compiled for b alone
    fresh_b = _renderer(b).render(4)
    np.testing.assert_array_equal(img_b, fresh_b)
    assert np.abs(ra.render(4) - img_b).max() > 0.05  # and a is not b


def test_different_structures_do_not_share_a_pass():
    a, w = _renderer(from_model("ggx", GGX_A)), _renderer(from_model("ward", GGX_A))
    assert a.structure != w.structure
    assert a.structure != _renderer(from_model("ggx", GGX_A), size=32).structure


def test_synthetic_recipes_of_the_same_components_share_a_shader():
    # the bank's Disney recipes are all one Disney component: one shader, one compiled pass
    mats = {m.name: m for m in synthetic.load("all")}
    disney = [m for m in mats.values() if m.shader[0] is mats["disney-gold-metal"].shader[0]]
    assert len(disney) >= 2
    s1, s2 = (from_measured(m) for m in disney[:2])
    assert s1.structure() == s2.structure()
    # the shader is the material's evaluate
    w = jnp.asarray([[0.3, 0.1, 0.9], [0.0, 0.6, 0.8]])
    w = w / jnp.linalg.norm(w, axis=-1, keepdims=True)
    for m in disney:
        fn, params = m.shader
        np.testing.assert_allclose(np.asarray(fn(params, w, w[::-1])), np.asarray(m.evaluate(w, w[::-1])),
                                   rtol=1e-14)


def test_nbrdf_materials_share_one_pass(nbrdf_dir):
    from brdffit.data.nbrdf import nbrdf_material

    a, b = (from_measured(nbrdf_material(nbrdf_dir / f"{n}.h5")) for n in ("gold-metallic-paint", "red-fabric"))
    assert a.structure() == b.structure()
    ra, rb = _renderer(a, 16), _renderer(b, 16)
    assert ra.structure == rb.structure
    img_a, img_b = ra.render(2), rb.render(2)
    assert np.abs(img_a - img_b).max() > 0.01


def test_report_sphere_grid_reuses_passes_across_materials():
    recs = [{"model": "ggx", "params": GGX_A, "error": 0.1}]
    mats = synthetic.load("all")
    ref = compare.render_sphere(from_measured(mats[0]), "sun", 16, 2)
    assert ref.shape == (16, 16, 3)
    n = len(trace._PASSES)
    compare.render_sphere(from_model(recs[0]["model"], GGX_B), "sun", 16, 2)
    compare.render_sphere(from_model(recs[0]["model"], GGX_A), "sun", 16, 2)
    assert len(trace._PASSES) <= n + 1


def test_a_shader_too_big_to_replay_on_scalars_is_evaluated_on_arrays():
    """The replay's size is capped (`scalarize.MAX_SCALAR_OPS`): GTR's 96-node Λ quadrature (~11k scalar ops,
    a tens-of-seconds compile) is shaded on arrays, every closed-form model in the registry (≤ 350) on scalars;
    both paths give the model's values."""
    from brdffit.render import scalarize as sc
    from brdffit.render.scalarize import NotScalarizable, scalarizable

    gtr = from_model("microfacet:gtr:smith-correlated:schlick", {"alpha": 0.3, "gamma": 1.5})
    assert not gtr._scalar_brdf and from_model("disney")._scalar_brdf and from_model("ggx")._scalar_brdf
    with pytest.raises(NotScalarizable, match="scalar operations"):
        z = V(jnp.float32(0.3), jnp.float32(0.1), jnp.float32(0.9))
        sc.scalarize(gtr.shader, z, z, params=gtr.params)
    assert scalarizable(from_model("disney").shader, params=from_model("disney").params)
    wi = jnp.asarray([[0.3, 0.2, 0.93]], jnp.float32)
    wi = wi / jnp.linalg.norm(wi)
    wo = jnp.asarray([[-0.25, 0.1, 0.96]], jnp.float32)
    wo = wo / jnp.linalg.norm(wo)
    model = get_model("microfacet:gtr:smith-correlated:schlick")
    want = np.asarray(model.eval(model.params_from({"alpha": 0.3, "gamma": 1.5}), wi, wo))
    np.testing.assert_allclose(np.asarray(gtr.brdf(wi, wo)), want, rtol=1e-4)
