"""`Material`: one reflectance target behind one interface, what every data loader returns.

The loaders are `brdffit.data.merl.merl_material` (MERL `.binary`), `brdffit.data.nbrdf.nbrdf_material`
(NBRDF `.h5`) and `brdffit.data.synthetic.load` (the synthetic bank); `brdffit.data.sources.load_materials`
picks the loader for a DATA spec. This module imports only `brdffit.geometry` from the package, so every loader
can use it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import jax.numpy as jnp

from brdffit.geometry import rotate_z


@dataclass(frozen=True)
class Material:
    """One reflectance target.

    evaluate: jax-traceable f(wi (..., 3), wo (..., 3)) -> (..., 3) float64 linear RGB in 1/sr, NaN where the
        data has no valid value, 0 below the horizon.
    sampler: optional f(mset) -> (N, 3) used by `sample` instead of evaluating at `mset.wi, mset.wo` — MERL
        materials look up bins exactly through `mset.index`; a synthetic target may return pre-sampled values.
    shader: optional (fn, params) with fn(params, wi, wo) = evaluate(wi, wo), params a pytree of arrays — the
        same function for every material of its kind (an NBRDF network's weights, a synthetic recipe's component
        params), so that the renderer compiles one pass for all of them (`brdffit.render.scene.from_measured`).
    anisotropic: True when the reflectance depends on the azimuth φh of the half vector (a brushed metal, a
        satin): `brdffit fit` then fits and scores every model on the 4-D sets (`brdffit.measure_aniso`).
    tangent_angle: the angle (rad, about the normal) from the data's x axis to the material's tangent, as a
        measurement records the sample's orientation. `sample` and `in_tangent_frame` give the data in the
        tangent's frame (x along the tangent), the frame the anisotropic models are written in, so that fits,
        renders and exports of an anisotropic material need no rotation parameter. `evaluate` stays in the
        data's own frame.
    """

    name: str
    source: str
    kind: str
    evaluate: Callable
    sampler: Callable | None = None
    shader: tuple | None = None
    anisotropic: bool = False
    tangent_angle: float = 0.0

    def sample(self, mset):
        """Values (N, 3) on a measurement set (`brdffit.measure.MeasurementSet`; NaN in invalid bins), in the
        material's tangent frame (`tangent_angle`): the set's directions are rotated into the data's frame
        before the sampler or `evaluate` sees them (its bin indices stay)."""
        if self.tangent_angle != 0.0:
            mset = mset._replace(wi=rotate_z(mset.wi, self.tangent_angle), wo=rotate_z(mset.wo, self.tangent_angle))
        if self.sampler is not None:
            return jnp.asarray(self.sampler(mset))
        return jnp.asarray(self.evaluate(mset.wi, mset.wo))

    def in_tangent_frame(self, wi, wo):
        """f at directions given in the material's tangent frame: evaluate(R wi, R wo), R the rotation by
        `tangent_angle` about the normal."""
        if self.tangent_angle == 0.0:
            return self.evaluate(wi, wo)
        return self.evaluate(rotate_z(wi, self.tangent_angle), rotate_z(wo, self.tangent_angle))


@functools.cache
def rotated_shader(fn: Callable) -> Callable:
    """shader((params, angle), wi, wo) = fn(params, R wi, R wo), R the rotation by `angle` about the normal: a
    shader seen in a frame turned by −angle (one function per `fn`, so render passes built on it stay shared)."""

    def shader(params, wi, wo):
        inner, angle = params
        return fn(inner, rotate_z(wi, angle), rotate_z(wo, angle))

    return shader
