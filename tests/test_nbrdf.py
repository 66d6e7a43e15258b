"""NBRDF networks (Sztrajman et al. 2021): the shared networks load, JAX matches numpy, bad files refused."""

import h5py
import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.data.nbrdf import nbrdf_eval, nbrdf_inputs, nbrdf_material, read_nbrdf
from brdffit.errors import DataError
from brdffit.geometry import half_diff_to_io

# (θh, θd, φd) including negative φd and φd > π (the network is evaluated over the full range, as trained)
ANGLES = np.array(
    [
        [0.0, 0.0, 0.0],
        [0.05, 0.2, 0.3],
        [0.4, 0.6, 1.2],
        [0.8, 0.3, 2.5],
        [1.2, 0.2, -0.7],
        [0.3, 1.1, 4.0],
        [1.45, 0.05, 1.6],
    ]
)


def numpy_forward(path, theta_h, theta_d, phi_d):
    """The network written out by hand: Keras kernels (in, out), ReLU, ReLU, max(exp(x) - 1, 0)."""
    with h5py.File(path, "r") as f:
        layers = [
            (f[f"dense_{k}/dense_{k}/kernel:0"][()].astype(np.float64), f[f"dense_{k}/dense_{k}/bias:0"][()])
            for k in (1, 2, 3)
        ]
    x = np.stack(
        [
            np.sin(theta_h),
            np.zeros_like(theta_h),
            np.cos(theta_h),
            np.sin(theta_d) * np.cos(phi_d),
            np.sin(theta_d) * np.sin(phi_d),
            np.cos(theta_d),
        ],
        axis=-1,
    )
    for k, (W, b) in enumerate(layers):
        x = x @ W + b.astype(np.float64)
        x = np.maximum(x, 0.0) if k < 2 else np.maximum(np.exp(x) - 1.0, 0.0)
    return x


def test_all_shared_networks_load(nbrdf_dir):
    files = sorted(nbrdf_dir.glob("*.h5"))
    assert len(files) == 100
    for p in files:
        w = read_nbrdf(p)
        shapes = [(W.shape, b.shape) for W, b in w.layers]
        assert shapes == [((6, 21), (21,)), ((21, 21), (21,)), ((21, 3), (3,))]
        assert all(W.dtype == jnp.float64 for W, _ in w.layers)


@pytest.mark.parametrize("name", ["gold-metallic-paint", "white-diffuse-bball", "chrome", "blue-fabric"])
def test_jax_matches_numpy_forward_pass(nbrdf_dir, name):
    path = nbrdf_dir / f"{name}.h5"
    th, td, pd = ANGLES.T
    expected = numpy_forward(path, th, td, pd)
    wi, wo = half_diff_to_io(jnp.asarray(th), jnp.asarray(0.7), jnp.asarray(td), jnp.asarray(pd))
    assert np.all(np.asarray(wi[:, 2]) > 0) and np.all(np.asarray(wo[:, 2]) > 0)
    got = np.asarray(nbrdf_eval(read_nbrdf(path), wi, wo))
    assert got.shape == (len(ANGLES), 3)
    assert np.all(expected > 0)
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=0)
    # the inputs are exactly docs/formats.md: (sin θh, 0, cos θh, d)
    x = np.asarray(nbrdf_inputs(wi, wo))
    np.testing.assert_allclose(x[:, 0], np.sin(th), atol=1e-12)
    np.testing.assert_allclose(x[:, 1], 0.0, atol=1e-12)


def test_material_is_zero_below_horizon_and_batched(nbrdf_dir):
    m = nbrdf_material(nbrdf_dir / "gold-metallic-paint.h5")
    assert (m.name, m.kind) == ("gold-metallic-paint", "nbrdf")
    wi = jnp.array([[0.3, 0.1, 0.9], [0.3, 0.1, -0.9], [0.0, 0.6, 0.8]])
    wi = wi / jnp.linalg.norm(wi, axis=-1, keepdims=True)
    wo = jnp.array([[-0.2, 0.0, 0.97], [-0.2, 0.0, 0.97], [0.0, 0.8, -0.6]])
    wo = wo / jnp.linalg.norm(wo, axis=-1, keepdims=True)
    f = np.asarray(m.evaluate(wi, wo))
    assert f.shape == (3, 3) and np.all(f[0] > 0) and np.all(f[1:] == 0)
    f2 = np.asarray(m.evaluate(wi.reshape(3, 1, 3), wo.reshape(3, 1, 3)))
    assert f2.shape == (3, 1, 3) and np.allclose(f2[:, 0], f)


def _write_h5(path, layers):
    with h5py.File(path, "w") as f:
        for k, (W, b) in enumerate(layers, start=1):
            g = f.create_group(f"dense_{k}/dense_{k}")
            if W is not None:
                g["kernel:0"] = W
            if b is not None:
                g["bias:0"] = b


def _good():
    rng = np.random.default_rng(0)
    return [(rng.normal(size=s), rng.normal(size=s[1])) for s in ((6, 21), (21, 21), (21, 3))]


def test_bad_files_are_refused(tmp_path):
    ok = tmp_path / "ok.h5"
    _write_h5(ok, _good())
    assert len(read_nbrdf(ok).layers) == 3

    no_layers = tmp_path / "empty.h5"
    with h5py.File(no_layers, "w") as f:
        f["something_else"] = np.zeros(3)
    with pytest.raises(
        DataError, match=r"empty\.h5: missing dataset dense_1/dense_1/kernel:0; expected a Keras"
    ):
        read_nbrdf(no_layers)

    layers = _good()
    layers[2] = (layers[2][0], None)
    _write_h5(tmp_path / "nobias.h5", layers)
    with pytest.raises(DataError, match=r"nobias\.h5: missing dataset dense_3/dense_3/bias:0"):
        read_nbrdf(tmp_path / "nobias.h5")

    layers = _good()
    layers[0] = (np.zeros((5, 21)), np.zeros(21))
    _write_h5(tmp_path / "shape.h5", layers)
    with pytest.raises(
        DataError, match=r"shape\.h5: layer dense_1 has kernel \(5, 21\).*expected kernel \(6, width\)"
    ):
        read_nbrdf(tmp_path / "shape.h5")

    layers = _good()
    layers[2] = (np.zeros((21, 4)), np.zeros(4))
    _write_h5(tmp_path / "out.h5", layers)
    with pytest.raises(
        DataError, match=r"out\.h5: layer dense_3 has kernel \(21, 4\).*expected kernel \(21, 3\)"
    ):
        read_nbrdf(tmp_path / "out.h5")

    layers = _good()
    layers[1] = (layers[1][0], np.full(21, np.nan))
    _write_h5(tmp_path / "nan.h5", layers)
    with pytest.raises(DataError, match=r"nan\.h5: layer dense_2 holds non-finite weights"):
        read_nbrdf(tmp_path / "nan.h5")

    (tmp_path / "text.h5").write_text("not hdf5 at all\n")
    with pytest.raises(DataError, match=r"text\.h5: not an HDF5 file"):
        read_nbrdf(tmp_path / "text.h5")
    with pytest.raises(DataError, match=r"missing\.h5: no such file"):
        read_nbrdf(tmp_path / "missing.h5")
