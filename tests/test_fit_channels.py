"""Channel-separable fits (brdffit.fit.channels, docs/fitting.md "Separable channels"): the channel model is the
model's own lobe on one channel, the three channel problems add up to the model's error, and the assembled params
are in the fitter's coordinate order."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import draw_identifiable, random_pairs

from brdffit import metrics
from brdffit.fit import channels
from brdffit.fit import space as fs
from brdffit.measure import measurement_set
from brdffit.models import get_model


def test_channel_model_is_the_lobe_on_one_channel():
    sgd = get_model("sgd")
    one = channels.channel_model(sgd)
    assert one.fit_space().params == tuple(dataclasses.replace(p, rgb=False) for p in sgd.fit_space().params)
    assert not one.rgb_lobe and not one.fit_space().separable
    truth = draw_identifiable(sgd, np.random.default_rng(3))
    wi, wo = (jnp.asarray(a) for a in random_pairs(500, seed=5))
    full = np.asarray(jax.jit(sgd.eval)(sgd.params_from(truth), wi, wo))  # jitted: eagerly every op compiles apiece
    ev = jax.jit(one.eval)
    for c in range(3):
        p = {k: (v[c] if isinstance(v, list) else v) for k, v in truth.items()}
        p = one.params_from({**p, "kd": [truth["kd"][c]] * 3, "ks": [truth["ks"][c]] * 3})
        v = np.asarray(ev(p, wi, wo))
        np.testing.assert_allclose(v, np.repeat(full[:, c : c + 1], 3, axis=1), rtol=1e-13, atol=1e-300)


def test_channel_errors_add_up_to_the_model_error():
    """E² = Σ_c E_c² / 3, E_c the Ngan error of the data's channel c copied into all three (what each channel fit
    minimises)."""
    mset = measurement_set((3, 8, 16))
    sgd = get_model("sgd")
    rng = np.random.default_rng(4)
    ev = jax.jit(sgd.eval)
    data = jnp.asarray(ev(sgd.params_from(draw_identifiable(sgd, rng)), mset.wi, mset.wo))
    model = jnp.asarray(ev(sgd.params_from(draw_identifiable(sgd, rng)), mset.wi, mset.wo))
    per = [float(metrics.ngan_error(m, d, mset)) ** 2
           for m, d in zip(channels.split_channels(model), channels.split_channels(data), strict=True)]
    assert float(metrics.ngan_error(model, data, mset)) ** 2 == pytest.approx(sum(per) / 3, rel=1e-12)


def test_assemble_orders_coordinates_like_the_fitter():
    space = get_model("sgd").fit_space()
    p = len(space.params)
    us = jnp.arange(3 * p, dtype=float).reshape(3, p)  # (channel fit, its coordinate)
    u, params = channels.assemble(us, {"alpha": jnp.array([1.0, 2.0, 3.0]), "ks": jnp.eye(3) * 7.0})
    names = fs.coordinate_names(space)
    assert names[:3] == ["alpha[r]", "alpha[g]", "alpha[b]"]
    np.testing.assert_array_equal(np.asarray(u)[:3], [us[0, 0], us[1, 0], us[2, 0]])
    np.testing.assert_array_equal(np.asarray(params["ks"]), [7.0, 7.0, 7.0])
    np.testing.assert_array_equal(np.asarray(params["alpha"]), [1.0, 2.0, 3.0])


def test_a_model_with_shared_shape_params_is_not_separable():
    with pytest.raises(ValueError, match="not channel-separable"):
        channels.channel_model(get_model("ggx"))


def test_a_fit_with_its_g1_switched_off_is_polished_again_from_the_mild_correction():
    """SGD's `restart_at_upper` (docs/fitting.md, "Separable channels"): a channel fit that ends with θ0 at π/2 has
    G1 ≡ 1, where Λ, c and k have no gradient. Noise-free data of a real correction (θ0 = 0.4), the fit's point
    at that trap (the lobe's other params true): the restart reaches the data (cost < 1e-12 of the data's, error
    < 1e-6 of its RMS) and adds its steps; at a point with θ0 inside its box nothing runs (the same u, steps and
    flag back)."""
    import jax

    from brdffit.fit import engine
    from brdffit.fit.varpro import target

    one = channels.channel_model(get_model("sgd"))
    space = one.fit_space()
    mset = measurement_set((3, 6, 12))
    truth = {"alpha": 0.08, "p": 0.7, "F0": 0.9, "F1": 0.1, "Lambda": 2.0, "c": 0.3, "k": 4.0, "theta0": 0.4}
    data = jax.jit(one.eval)(one.params_from({**truth, "kd": [0.05] * 3, "ks": [0.6] * 3}), mset.wi, mset.wo)
    tg = target(mset, data)
    proj = engine.projection(one)
    config = engine.FitConfig()

    @jax.jit
    def restart(u0):  # one program: the restart, and the costs and error the test reads (eager ops compile apiece)
        u, n, conv = engine._restart_at_upper(proj, space, u0, jnp.asarray(7), jnp.asarray(False), tg, config)
        fitted = one.eval(one.params_from(engine.named_params(proj, u, tg)), mset.wi, mset.wo)
        return u, n, conv, proj.cost(u0, tg), proj.cost(u, tg), metrics.ngan_error(fitted, data, mset)

    scale = float(jnp.sum(tg.data**2 * tg.s2))
    rms = float(metrics.ngan_error(jnp.zeros_like(data), data, mset))
    trap = jnp.asarray(fs.coordinates_of(space, {**truth, "Lambda": 1e8, "c": 1e-6, "k": 5.0, "theta0": np.pi / 2}))
    assert fs.at_bound(space, trap)
    u, n, conv, cost0, cost, error = restart(trap)
    assert float(cost0) > 1e-4 * scale
    assert float(cost) < 1e-12 * scale and int(n) > 7 and bool(conv)
    assert float(error) < 1e-6 * rms
    inside = jnp.asarray(fs.coordinates_of(space, truth))
    u2, n2, conv2, *_ = restart(inside)
    assert np.array_equal(np.asarray(u2), np.asarray(inside)) and int(n2) == 7 and not bool(conv2)
