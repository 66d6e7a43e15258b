"""The model abstraction and the registry.

A model is a pure function of (params, wi, wo) -> f (..., 3) in 1/sr, linear RGB, not multiplied by cos θi,
zero below the horizon (DESIGN.md §3). Params are a dict name -> jnp array: RGB params have shape (3,),
scalar params shape (). Each parameter declares bounds and a default.

The fitted family of DESIGN.md §4 is "kd/π + ks · lobe(shape)": `LinearModel` holds such a model's lobe
(per unit ks, shape (..., 3)) so the fitter can solve kd, ks in closed form (variable projection) and iterate
on the shape parameters only. Other models (Oren-Nayar, Disney, microfacet) are plain `Model`s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import jax.numpy as jnp

from brdffit.errors import BrdffitError
from brdffit.geometry import above


class UnknownModelError(BrdffitError, KeyError):
    """Raised for a model name that is not in the registry; the message lists the valid names."""

    def __str__(self):  # KeyError quotes its message; keep it readable
        return str(self.args[0])


@dataclass(frozen=True)
class Param:
    """One named parameter: bounds [lower, upper], a default, RGB (shape (3,)) or scalar, and what it means."""

    name: str
    lower: float
    upper: float
    default: float
    rgb: bool = False
    doc: str = ""

    @property
    def shape(self) -> tuple[int, ...]:
        return (3,) if self.rgb else ()


KD = Param("kd", 0.0, float("inf"), 0.2, rgb=True, doc="Lambertian albedo (f = kd/π; physically ≤ 1)")
KS = Param("ks", 0.0, float("inf"), 0.1, rgb=True, doc="specular lobe scale")


@dataclass(frozen=True)
class Model:
    """A BRDF model: name, parameters, and `eval(params, wi, wo) -> (..., 3)`."""

    name: str
    params: tuple[Param, ...]
    eval_fn: Callable
    summary: str = ""
    reciprocal: bool = True
    energy_conserving: bool = False  # white-furnace albedo ≤ 1 promised (with F = 1 where it has an F)
    fitted: bool = False  # one of the DESIGN.md §4 fitted models
    tags: tuple[str, ...] = field(default_factory=tuple)

    def eval(self, params, wi, wo):
        return self.eval_fn(params, wi, wo)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(f"model {self.name!r} has no parameter {name!r} (has {', '.join(self.param_names)})")

    def defaults(self) -> dict:
        """Default params as a dict of float64 arrays."""
        return {p.name: jnp.full(p.shape, p.default, dtype=jnp.float64) for p in self.params}

    def params_from(self, values: dict) -> dict:
        """Params from plain numbers/lists (e.g. a results.jsonl line); missing names take the default."""
        out = self.defaults()
        for k, v in values.items():
            p = self.param(k)
            out[k] = jnp.broadcast_to(jnp.asarray(v, dtype=jnp.float64), p.shape)
        return out


@dataclass(frozen=True)
class LinearModel(Model):
    """f = kd/π + ks ⊙ lobe(shape, wi, wo), zero below the horizon (Ngan et al. 2005, §4).

    `lobe_fn(shape, wi, wo)` returns the lobe per unit ks with shape (..., 3) (the three channels share the
    shape params). `rgb_lobe` says the lobe may differ per channel (He's wavelength dependence); otherwise
    its three channels are equal (a scalar lobe broadcast), which the fitter uses to form each product of
    lobe values once instead of per channel. `shape_params` are the non-linear parameters the fitter
    iterates on; `has_lobe` is False for Lambert.
    """

    lobe_fn: Callable | None = None
    shape_params: tuple[Param, ...] = ()
    lobe_albedos: tuple[Param, ...] = ()
    rgb_lobe: bool = False

    def lobe(self, shape, wi, wo):
        return self.lobe_fn(shape, wi, wo)

    @property
    def has_lobe(self) -> bool:
        return self.lobe_fn is not None


def linear_model(name, shape_params, lobe_fn, summary, lobe_albedos=(KS,), **kw) -> LinearModel:
    """Build a `kd/π + Σ_j a_j·lobe_j` model; eval is derived from the lobes, masked to the upper hemisphere.

    With one albedo (the default, `ks`) `lobe_fn` returns (..., 3); with several it returns (L, ..., 3), one
    lobe per albedo param in `lobe_albedos` (e.g. a two-lobe model with `ks`, `ks2`).
    """
    shape_params = tuple(shape_params)
    lobe_albedos = tuple(lobe_albedos)
    params = (KD,) + (lobe_albedos + shape_params if lobe_fn is not None else ())

    def eval_fn(p, wi, wo):
        mask = above(wi, wo)[..., None]
        f = jnp.broadcast_to(p["kd"] / jnp.pi, wi.shape[:-1] + (3,))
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
        lobe_albedos=lobe_albedos if lobe_fn is not None else (),
        fitted=kw.pop("fitted", True),
        **kw,
    )


REGISTRY: dict[str, Model] = {}


def register(model: Model) -> Model:
    if model.name in REGISTRY:
        raise ValueError(f"model {model.name!r} registered twice")
    REGISTRY[model.name] = model
    return model


def get_model(name: str) -> Model:
    """The registered model `name`; 'microfacet:NDF:G:F' builds (and registers) that microfacet combination."""
    if name not in REGISTRY and name.startswith("microfacet:"):
        from brdffit.models.microfacet import microfacet_from_name

        return microfacet_from_name(name)
    try:
        return REGISTRY[name]
    except KeyError:
        raise UnknownModelError(f"unknown model {name!r}; valid models: {', '.join(sorted(REGISTRY))}") from None


def fitted_models() -> list[str]:
    """The DESIGN.md §4 fitted set, in registry order."""
    return [n for n, m in REGISTRY.items() if m.fitted]
