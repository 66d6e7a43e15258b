"""The model abstraction (docs/models.md).

A model is a pure function of (params, wi, wo) -> f (..., 3) in 1/sr, linear RGB, not multiplied by cos θi,
zero below the horizon (docs/conventions.md). Params are a dict name -> jnp array: RGB params have shape (3,),
scalar params shape (). Each parameter declares bounds and a default.

The fitted family is "kd/π + Σ_j a_j · lobe_j(shape)" (Ngan et al. 2005, §4): a `LinearModel` holds such a
model's lobes (per unit albedo, shape (..., 3)) so the fitter can solve the albedos in closed form (variable
projection) and iterate on the shape parameters only. Other models (Oren-Nayar, Disney, the composable
microfacet family) are plain `Model`s: evaluated, rendered and tested; a plain model that declares a `space`
over all its params (the glTF 2.0 BRDF) is fitted on its explicit residual (`brdffit.fit.direct`).

What is specific to one model lives on the model, never in the fitter, report or renderer:
- `space` (`brdffit.models.space.FitSpace`): its fit coordinates, canonical form and start strategy;
- `sampling_roughness(params)`: a GGX α whose visible-normal sampling matches the lobe's width, for the
  renderer's importance sampling (None: the renderer samples the cosine-weighted hemisphere only).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp

from brdffit.geometry import above
from brdffit.models.param import Param
from brdffit.models.space import FitSpace


def _float():
    """JAX's float width now: float64 with x64 on (brdffit.precision), else float32 (rendering)."""
    return jax.dtypes.canonicalize_dtype(jnp.float64)


KD = Param("kd", 0.0, float("inf"), 0.2, rgb=True, doc="Lambertian albedo (f = kd/π; physically ≤ 1)")
KS = Param("ks", 0.0, float("inf"), 0.1, rgb=True, doc="specular lobe scale")


@dataclass(frozen=True)
class Model:
    """A BRDF model: name, parameters, and `eval(params, wi, wo) -> (..., 3)`.

    Flags the registry-wide tests check (tests/test_registry.py): `reciprocal` (f(wi, wo) = f(wo, wi)),
    `energy_conserving` (white-furnace albedo ≤ 1 at unit albedos, with F = 1 where it has an F; the param
    values that make F = 1 are `furnace_params`, e.g. {"f0": 1.0}), `fitted` (one of the Ngan et al. 2005
    fitted set). `reference` is the paper (authors, year, title, equations). `tags` classify the model
    ("report": in the report's default set besides the fitted ones). `counterparts` name the models the report
    compares it with: ("mirror", M) — the same lobe about the mirror direction instead of the half vector (Ngan
    et al. 2005, §5.2); ("one-lobe", M) — the one-lobe model of which this is the two-lobe extension.
    `eval_cost` is the evaluation cost per bin relative to a closed-form lobe (GGX = 1), e.g. ~10 for a
    numerical Smith Λ; tests use it to keep expensive models on sparser sets. `space` (a `FitSpace` over
    all the params) makes a plain model fittable without variable projection (`brdffit.fit.direct`); a
    `LinearModel`'s `space` is over its shape params. `anisotropic` models depend on the azimuth in the
    tangent frame (x tangent, y bitangent) and are fitted and compared on the 4-D measurement sets
    (`brdffit.measure_aniso`); ("isotropic", M) in `counterparts` names the model they reduce to, and
    `roughness_axes(params)` gives the lobe's widths along x and y as GGX-equivalent α (`sampling_roughness` is
    then the narrower one)."""

    name: str
    params: tuple[Param, ...]
    eval_fn: Callable
    summary: str = ""
    reciprocal: bool = True
    energy_conserving: bool = False
    fitted: bool = False
    tags: tuple[str, ...] = field(default_factory=tuple)
    reference: str = ""
    sampling_roughness: Callable[[dict], float] | None = None
    furnace_params: tuple[tuple[str, float], ...] = ()
    counterparts: tuple[tuple[str, str], ...] = ()
    eval_cost: float = 1.0
    space: FitSpace | None = None
    anisotropic: bool = False  # depends on the half vector's azimuth φh: fitted on the 4-D sets (measure_aniso)
    roughness_axes: Callable[[dict], tuple[float, float]] | None = None  # anisotropic: the lobe's α along x, y

    def eval(self, params, wi, wo):
        return self.eval_fn(params, wi, wo)

    def fit_space(self) -> FitSpace | None:
        """The coordinates the fitter iterates on; None: the model cannot be fitted."""
        return self.space

    @property
    def fittable(self) -> bool:
        return self.fit_space() is not None

    @property
    def albedo_names(self) -> tuple[str, ...]:
        """Names of the params the fitter solves in closed form (none for a plain model)."""
        return ()

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(f"model {self.name!r} has no parameter {name!r} (has {', '.join(self.param_names)})")

    def defaults(self) -> dict:
        """Default params as a dict of arrays (float64 where JAX has x64 on, as for fitting; else float32)."""
        return {p.name: jnp.full(p.shape, p.default, dtype=_float()) for p in self.params}

    def params_from(self, values: dict) -> dict:
        """Params from plain numbers/lists (e.g. a results.jsonl line); missing names take the default."""
        out = self.defaults()
        for k, v in values.items():
            p = self.param(k)
            out[k] = jnp.broadcast_to(jnp.asarray(v, dtype=_float()), p.shape)
        return out


@dataclass(frozen=True)
class LinearModel(Model):
    """f = [kd/π] + Σ_j a_j ⊙ lobe_j(shape, wi, wo), zero below the horizon (Ngan et al. 2005, §4).

    `lobe_fn(shape, wi, wo)` returns the lobe per unit albedo, (..., 3), or (L, ..., 3) for L lobes (one per
    param of `lobe_albedos`). `rgb_lobe` says the lobe may differ per channel (He's wavelength dependence, RGB
    shape params); otherwise its three channels are equal (a scalar lobe broadcast), which the fitter uses to
    form each product of lobe values once instead of per channel. `shape_params` are the non-linear
    parameters the fitter iterates on (through `space` when the model has one); `diffuse` says whether the
    model has the kd/π term (renderer-native conductors do not); `has_lobe` is False for Lambert.
    """

    lobe_fn: Callable | None = None
    shape_params: tuple[Param, ...] = ()
    lobe_albedos: tuple[Param, ...] = ()
    rgb_lobe: bool = False
    diffuse: bool = True

    def lobe(self, shape, wi, wo):
        return self.lobe_fn(shape, wi, wo)

    @property
    def has_lobe(self) -> bool:
        return self.lobe_fn is not None

    @property
    def albedo_names(self) -> tuple[str, ...]:
        """Names of the linear RGB params, in the fitter's order: kd first (if any), then the lobe scales."""
        return (("kd",) if self.diffuse else ()) + tuple(p.name for p in self.lobe_albedos)

    def fit_space(self) -> FitSpace:
        """The model's `space`, or its shape params iterated directly."""
        return self.space if self.space is not None else FitSpace(tuple(self.shape_params))


def linear_model(
    name, shape_params, lobe_fn, summary, lobe_albedos=(KS,), diffuse=True, identifiable=(), **kw
) -> LinearModel:
    """Build a `[kd/π] + Σ_j a_j·lobe_j` model; eval is derived from the lobes, masked to the upper hemisphere.

    With one albedo (the default, `ks`) `lobe_fn` returns (..., 3); with several it returns (L, ..., 3), one
    lobe per albedo param in `lobe_albedos` (e.g. a two-lobe model with `ks`, `ks2`). `diffuse=False` drops
    the kd/π term (the model is then the lobes alone). `identifiable` (see `FitSpace`) gives a model without
    a reparametrised `space` the ranges in which the measurement set determines its shape params. `fitted`
    (default False) marks the Ngan et al. 2005 fitted set only.
    """
    shape_params = tuple(shape_params)
    lobe_albedos = tuple(lobe_albedos) if lobe_fn is not None else ()
    if not diffuse and lobe_fn is None:
        raise ValueError(f"model {name!r}: a model with neither a diffuse term nor a lobe is zero")
    params = ((KD,) if diffuse else ()) + lobe_albedos + (shape_params if lobe_fn is not None else ())
    if identifiable and "space" not in kw:
        kw["space"] = FitSpace(shape_params, identifiable=tuple(identifiable))

    def eval_fn(p, wi, wo):
        mask = above(wi, wo)[..., None]
        f = jnp.broadcast_to(p["kd"] / jnp.pi if diffuse else 0.0, wi.shape[:-1] + (3,))
        if lobe_fn is not None:
            lobes = lobe_fn(p, wi, wo)
            if len(lobe_albedos) == 1:
                f = f + p[lobe_albedos[0].name] * lobes
            else:
                for a, lobe in zip(lobe_albedos, lobes, strict=True):
                    f = f + p[a.name] * lobe
        return jnp.where(mask, f, 0.0)

    return LinearModel(
        name=name,
        params=params,
        eval_fn=eval_fn,
        summary=summary,
        lobe_fn=lobe_fn,
        shape_params=shape_params,
        lobe_albedos=lobe_albedos,
        diffuse=diffuse,
        fitted=kw.pop("fitted", False),
        **kw,
    )


def roughness_of(name: str) -> Callable[[dict], float]:
    """`sampling_roughness` for a model whose param `name` is a microfacet α (or a Beckmann RMS slope m)."""

    def alpha(params: dict) -> float:
        return float(jnp.mean(jnp.asarray(params[name])))

    return alpha


def roughness_of_exponent(name: str = "n") -> Callable[[dict], float]:
    """`sampling_roughness` for a Phong-type exponent n: the Beckmann α with the same lobe width,
    α = √(2/(n + 2)) (Walter et al. 2007, §5.2)."""

    def alpha(params: dict) -> float:
        n = float(jnp.mean(jnp.asarray(params[name])))
        return float(jnp.sqrt(2.0 / (max(n, 0.0) + 2.0)))

    return alpha
