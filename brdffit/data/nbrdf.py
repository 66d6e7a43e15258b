"""Neural BRDFs (Sztrajman, Rainer, Ritschel, Weyrich 2021, "Neural BRDF Representation and Importance
Sampling"): one small MLP per material, stored as Keras HDF5, evaluated here in JAX in float64.

Layout (docs/formats.md): datasets `dense_k/dense_k/kernel:0` (in, out) and `dense_k/dense_k/bias:0` (out,) for
k = 1, 2, 3 — a 6-21-21-3 network with ReLU, ReLU, then max(exp(x) − 1, 0). Input, from the Rusinkiewicz
coordinates of (wi, wo) with φh dropped (isotropy): (sin θh, 0, cos θh, dx, dy, dz), d = (sin θd cos φd,
sin θd sin φd, cos θd). Output: linear RGB BRDF in 1/sr (the scaled MERL values it was trained on); zero
where either direction is below the horizon. The network is evaluated as trained, over the full φd range.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.data.material import Material
from brdffit.errors import DataError
from brdffit.geometry import above, io_to_half_diff

N_LAYERS = 3
N_IN, N_OUT = 6, 3


class NbrdfWeights(NamedTuple):
    """The three dense layers as ((W1, b1), (W2, b2), (W3, b3)), float64 jnp arrays, W of shape (in, out)."""

    layers: tuple


def _layer_paths(k: int) -> tuple[str, str]:
    return f"dense_{k}/dense_{k}/kernel:0", f"dense_{k}/dense_{k}/bias:0"


def read_nbrdf(path) -> NbrdfWeights:
    """Load the weights of an NBRDF `.h5` (Sztrajman et al. 2021). `DataError` naming the file and what was
    expected if it is not HDF5, lacks a layer, or has shapes that do not chain 6 → … → 3."""
    import h5py

    path = Path(path)
    expected = "a Keras NBRDF .h5 with datasets dense_k/dense_k/kernel:0 and bias:0, k = 1..3 (6-21-21-3)"
    if not path.is_file():
        raise DataError(f"{path}: no such file; expected {expected}")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise DataError(f"{path}: not an HDF5 file; expected {expected}") from None
    layers = []
    with f:
        n_in = N_IN
        for k in range(1, N_LAYERS + 1):
            kp, bp = _layer_paths(k)
            for p in (kp, bp):
                if not isinstance(f.get(p), h5py.Dataset):
                    raise DataError(f"{path}: missing dataset {p}; expected {expected}")
            W, b = np.asarray(f[kp][()], dtype=np.float64), np.asarray(f[bp][()], dtype=np.float64)
            n_out = N_OUT if k == N_LAYERS else (W.shape[1] if W.ndim == 2 else -1)
            if W.shape != (n_in, n_out) or b.shape != (n_out,):
                want = f"({n_in}, {N_OUT})" if k == N_LAYERS else f"({n_in}, width)"
                raise DataError(
                    f"{path}: layer dense_{k} has kernel {W.shape} and bias {b.shape}; "
                    f"expected kernel {want} and a bias of the kernel's width"
                )
            if not (np.all(np.isfinite(W)) and np.all(np.isfinite(b))):
                raise DataError(f"{path}: layer dense_{k} holds non-finite weights")
            layers.append((jnp.asarray(W), jnp.asarray(b)))
            n_in = n_out
    return NbrdfWeights(tuple(layers))


def nbrdf_inputs(wi, wo):
    """Network input (..., 6) = (sin θh, 0, cos θh, dx, dy, dz) of direction pairs (docs/formats.md)."""
    theta_h, _, theta_d, phi_d = io_to_half_diff(wi, wo)
    st = jnp.sin(theta_d)
    return jnp.stack(
        [
            jnp.sin(theta_h),
            jnp.zeros_like(theta_h),
            jnp.cos(theta_h),
            st * jnp.cos(phi_d),
            st * jnp.sin(phi_d),
            jnp.cos(theta_d),
        ],
        axis=-1,
    )


def forward(weights: NbrdfWeights, x):
    """The MLP on inputs (..., 6): ReLU, ReLU, then max(exp(x) − 1, 0) -> (..., 3)."""
    (W1, b1), (W2, b2), (W3, b3) = weights.layers
    h = jax.nn.relu(x @ W1 + b1)
    h = jax.nn.relu(h @ W2 + b2)
    return jnp.maximum(jnp.expm1(h @ W3 + b3), 0.0)


@jax.jit
def nbrdf_eval(weights: NbrdfWeights, wi, wo):
    """f(wi, wo) (..., 3) in 1/sr of a network, 0 below the horizon. Compiled once per input shape."""
    wi, wo = jnp.asarray(wi, jnp.float64), jnp.asarray(wo, jnp.float64)
    f = forward(weights, nbrdf_inputs(wi, wo))
    return jnp.where(above(wi, wo)[..., None], f, 0.0)


def nbrdf_material(path):
    """A `Material` (kind "nbrdf") for an NBRDF `.h5`; weights are read and checked now (a few kB)."""
    path = Path(path)
    weights = read_nbrdf(path)

    def evaluate(wi, wo):
        return nbrdf_eval(weights, wi, wo)

    return Material(name=path.stem, source=str(path), kind="nbrdf", evaluate=evaluate, shader=(nbrdf_eval, weights))
