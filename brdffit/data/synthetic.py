"""The synthetic bank: materials built from models outside the fitted family (docs/formats.md).

Each one (a `Recipe`) is a sum of registry-model components, evaluated in float64 — two lobes of different width,
GGX on Oren–Nayar, conductor Fresnel from measured spectral n,k (via `brdffit.spectral`), Disney with
clearcoat and sheen, a retro-reflective felt, a metallic paint with a wide flake lobe under a clear coat, ...
None is a member of the fitted family, so every fitted model has a non-zero error on them, and the bank
needs no download: `brdffit report` with no DATA runs on `synthetic:all`.

Three anisotropic targets (a brushed aluminium, a satin with crossed lobes, a brushed steel whose tangent is
rotated 30° from the measurement axis) form `ANISOTROPIC_BANK`: their Materials say `anisotropic`, so they are
fitted on the 4-D sets, and `synthetic:all` (the isotropic report's bank) leaves them out.

Specs: `synthetic:NAME`, `synthetic:all`, `synthetic:anisotropic`, optionally with seeded multiplicative noise
`synthetic:NAME?noise=0.05&seed=1`: on a measurement set each bin is multiplied by exp(σ z − σ²/2)
(lognormal, unbiased in the mean), z ~ N(0, 1) drawn per MERL bin from a key of (seed, NAME), so the same bin
gets the same noise on every measurement set (on the 4-D sets a MERL bin spans φh: its bins at one
(θh, θd, φd) share one z). `evaluate` (used by the renderer) stays noise-free.
"""

from __future__ import annotations

import functools
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import parse_qsl

import jax
import jax.numpy as jnp

from brdffit.data.material import Material, rotated_shader
from brdffit.errors import DataError
from brdffit.merl_grid import N_BINS  # noise is drawn per MERL bin


@dataclass(frozen=True)
class Recipe:
    """How one synthetic material is made: a sum of registry-model components with fixed params (the bank's
    `Material`s evaluate it; `brdffit.fit.varpro.Target` is the fitter's weighted data, another concept)."""

    name: str
    description: str
    components: tuple  # ((model name, params dict | callable returning one), ...)
    material_class: str  # diffuse | plastic | metal | fabric | paint
    # the angle (rad) from the measurement frame's x axis to the material's tangent, about the normal: the
    # components are evaluated at directions rotated by −tangent_angle (0: the tangent is the x axis); the
    # Material records it (`Material.tangent_angle`), as a measurement records its sample's orientation
    tangent_angle: float = 0.0

    @property
    def anisotropic(self) -> bool:
        """True when a component is an anisotropic model (`Model.anisotropic`)."""
        from brdffit.models import get_model

        return any(get_model(name).anisotropic for name, _ in self.components)


def _conductor(metal: str) -> dict:
    """RGB-equivalent (η, k) of a real metal (brdffit.spectral, refractiveindex.info data)."""
    from brdffit.spectral import rgb_eta_k

    eta, k = rgb_eta_k(metal)
    return {"eta": [float(x) for x in eta], "k": [float(x) for x in k]}


def _metal(metal: str, **params):
    return lambda: {**_conductor(metal), **params}


BANK: tuple[Recipe, ...] = (
    Recipe(
        "two-lobe-plastic",
        "red plastic: Lambert + a sharp (α 0.04) and a wide (α 0.35) GGX lobe, F0 0.04",
        (
            ("lambert", {"kd": [0.30, 0.05, 0.04]}),
            ("ggx", {"kd": [0, 0, 0], "ks": [1.0, 1.0, 1.0], "alpha": 0.04, "f0": 0.04}),
            ("ggx", {"kd": [0, 0, 0], "ks": [0.6, 0.6, 0.6], "alpha": 0.35, "f0": 0.04}),
        ),
        "plastic",
    ),
    Recipe(
        "ggx-oren-nayar",
        "clay-like: Oren–Nayar (σ 0.6 rad) base with a GGX (α 0.2) coat",
        (
            ("oren-nayar", {"kd": [0.55, 0.35, 0.20], "sigma": 0.6}),
            ("ggx", {"kd": [0, 0, 0], "ks": [1.0, 1.0, 1.0], "alpha": 0.2, "f0": 0.05}),
        ),
        "plastic",
    ),
    Recipe(
        "gold",
        "polished gold: GGX (α 0.12), height-correlated Smith, conductor Fresnel from spectral n,k",
        (("microfacet:ggx:smith-correlated:conductor", _metal("gold", alpha=0.12, ks=[1.0, 1.0, 1.0])),),
        "metal",
    ),
    Recipe(
        "copper",
        "rough copper: Beckmann (α 0.3), conductor Fresnel from spectral n,k",
        (("microfacet:beckmann:smith-correlated:conductor", _metal("copper", alpha=0.3, ks=[1.0, 1.0, 1.0])),),
        "metal",
    ),
    Recipe(
        "aluminium-rough",
        "bead-blasted aluminium: GGX (α 0.45), separable Smith, conductor Fresnel",
        (("microfacet:ggx:smith-separable:conductor", _metal("aluminium", alpha=0.45, ks=[1.0, 1.0, 1.0])),),
        "metal",
    ),
    Recipe(
        "silver-gtr",
        "silver with long tails: GTR γ = 1.5 (α 0.08), V-groove G, conductor Fresnel",
        (
            (
                "microfacet:gtr:cook-torrance:conductor",
                _metal("silver", alpha=0.08, gamma=1.5, ks=[1.0, 1.0, 1.0]),
            ),
        ),
        "metal",
    ),
    Recipe(
        "disney-clearcoat",
        "Disney principled: red base, roughness 0.5, full clearcoat (gloss 0.9)",
        (
            (
                "disney",
                {"base_color": [0.6, 0.05, 0.05], "roughness": 0.5, "specular": 0.5, "clearcoat": 1.0,
                 "clearcoat_gloss": 0.9},
            ),
        ),
        "paint",
    ),
    Recipe(
        "disney-sheen-fabric",
        "Disney principled fabric: blue base, roughness 0.9, sheen 1, subsurface 0.6",
        (
            (
                "disney",
                {"base_color": [0.2, 0.3, 0.6], "roughness": 0.9, "sheen": 1.0, "sheen_tint": 0.5,
                 "subsurface": 0.6, "specular": 0.3},
            ),
        ),
        "fabric",
    ),
    Recipe(
        "felt-retro",
        "felt: Oren–Nayar (σ 1.0 rad) with a retro-reflective Lafortune lobe (Cxy = +Cz, n 2)",
        (
            ("oren-nayar", {"kd": [0.30, 0.30, 0.36], "sigma": 1.0}),
            ("lafortune", {"kd": [0, 0, 0], "ks": [0.08, 0.08, 0.09], "cxy": 0.7, "cz": 0.7, "n": 2.0}),
        ),
        "fabric",
    ),
    Recipe(
        "metallic-paint",
        "metallic paint: dark-blue base, clear coat (GGX α 0.03, η 1.5) over a wide aluminium flake lobe (α 0.5)",
        (
            ("lambert", {"kd": [0.01, 0.02, 0.08]}),
            ("microfacet:ggx:smith-correlated:dielectric", {"alpha": 0.03, "eta": 1.5, "ks": [1.0, 1.0, 1.0]}),
            ("microfacet:beckmann:smith-correlated:conductor", _metal("aluminium", alpha=0.5, ks=[0.15, 0.25, 0.6])),
        ),
        "paint",
    ),
    Recipe(
        "rough-plastic-gtr1",
        "green plastic with a GTR γ = 1 (Berry) dielectric lobe (α 0.15, η 1.5), V-groove G",
        (
            ("lambert", {"kd": [0.05, 0.30, 0.10]}),
            ("microfacet:gtr:cook-torrance:dielectric", {"alpha": 0.15, "gamma": 1.0, "eta": 1.5,
                                                              "ks": [1.0, 1.0, 1.0]}),
        ),
        "plastic",
    ),
    Recipe(
        "chalk",
        "chalk: Oren–Nayar only (σ 0.8 rad), a non-Lambertian diffuse",
        (("oren-nayar", {"kd": [0.80, 0.80, 0.75], "sigma": 0.8}),),
        "diffuse",
    ),
    Recipe(
        "black-glossy",
        "black glossy lacquer: almost no diffuse, a very sharp dielectric GGX lobe (α 0.015, η 1.5)",
        (
            ("lambert", {"kd": [0.01, 0.01, 0.01]}),
            ("microfacet:ggx:smith-correlated:dielectric", {"alpha": 0.015, "eta": 1.5, "ks": [1.0, 1.0, 1.0]}),
        ),
        "plastic",
    ),
    Recipe(
        "disney-gold-metal",
        "Disney principled metal: gold base colour, metallic 1, roughness 0.3",
        (("disney", {"base_color": [1.0, 0.77, 0.34], "metallic": 1.0, "roughness": 0.3}),),
        "metal",
    ),
)

#: anisotropic targets (`Recipe.anisotropic`): fitted and scored on the 4-D sets (`brdffit.measure_aniso`), so
#: not in `synthetic:all` (whose report is on the isotropic sets); `synthetic:anisotropic` names them all
ANISOTROPIC_BANK: tuple[Recipe, ...] = (
    Recipe(
        "brushed-aluminium",
        "brushed aluminium: anisotropic Beckmann (αx 0.05 along the brushing, αy 0.3), F0 0.9, under an isotropic "
        "GGX haze (α 0.4)",
        (
            ("beckmann-aniso", {"kd": [0, 0, 0], "ks": [0.91, 0.92, 0.93], "alpha_x": 0.05, "alpha_y": 0.3,
                                "f0": 0.9}),
            ("ggx", {"kd": [0.01, 0.01, 0.01], "ks": [0.12, 0.12, 0.13], "alpha": 0.4, "f0": 0.9}),
        ),
        "metal",
    ),
    Recipe(
        "satin",
        "satin weave: a strong warp lobe (anisotropic Ward, αx 0.07, αy 0.35) and a weaker weft lobe across it "
        "(αx 0.35, αy 0.07), on an Oren–Nayar base (σ 0.5 rad)",
        (
            ("oren-nayar", {"kd": [0.35, 0.05, 0.12], "sigma": 0.5}),
            ("ward-aniso", {"kd": [0, 0, 0], "ks": [0.30, 0.12, 0.18], "alpha_x": 0.07, "alpha_y": 0.35}),
            ("ward-aniso", {"kd": [0, 0, 0], "ks": [0.10, 0.04, 0.06], "alpha_x": 0.35, "alpha_y": 0.07}),
        ),
        "fabric",
    ),
    Recipe(
        "brushed-steel-rotated",
        "brushed steel whose brushing runs at 30° to the measurement x axis: a sharp anisotropic GGX lobe (α 0.04 "
        "along, 0.25 across the brushing, F0 0.55) over a wider Beckmann one from the coarser scratches (α 0.15 "
        "along, 0.6 across), a faint diffuse",
        (
            ("lambert", {"kd": [0.02, 0.02, 0.02]}),
            ("ggx-aniso", {"kd": [0, 0, 0], "ks": [0.75, 0.74, 0.72], "alpha_x": 0.04, "alpha_y": 0.25,
                           "f0": 0.55}),
            ("beckmann-aniso", {"kd": [0, 0, 0], "ks": [0.15, 0.15, 0.14], "alpha_x": 0.15, "alpha_y": 0.6,
                                "f0": 0.55}),
        ),
        "metal",
        tangent_angle=0.5235987755982988,
    ),
)

RECIPES = {t.name: t for t in BANK + ANISOTROPIC_BANK}


def names() -> list[str]:
    """The isotropic bank (`synthetic:all`)."""
    return [t.name for t in BANK]


def anisotropic_names() -> list[str]:
    """The anisotropic bank (`synthetic:anisotropic`)."""
    return [t.name for t in ANISOTROPIC_BANK]


def _components(recipe: Recipe):
    from brdffit.models import get_model

    out = []
    for model_name, params in recipe.components:
        model = get_model(model_name)
        values = params() if callable(params) else params
        out.append((model, model.params_from(values)))
    return tuple(out)


@functools.cache
def _sum_shader(model_names: tuple) -> Callable:
    """shader(params, wi, wo) = Σ_j model_j.eval(params[j], wi, wo): one function per list of component models,
    shared by every recipe built from them."""
    from brdffit.models import get_model

    models = [get_model(n) for n in model_names]

    def shader(params, wi, wo):
        return sum(m.eval(p, wi, wo) for m, p in zip(models, params, strict=True))

    return shader


@functools.cache
def shader(name: str) -> tuple:
    """(fn, params) of the noise-free target `name`: fn(params, wi, wo) sums its components (`Material.shader`);
    with a `tangent_angle` the components see the directions turned into the tangent's frame (by −angle)."""
    recipe = RECIPES[name]
    comps = _components(recipe)
    fn, params = _sum_shader(tuple(model.name for model, _ in comps)), tuple(p for _, p in comps)
    if recipe.tangent_angle == 0.0:
        return fn, params
    return rotated_shader(fn), (params, jnp.asarray(-recipe.tangent_angle, jnp.float64))


@functools.cache
def evaluator(name: str):
    """f(wi, wo) -> (..., 3) of the noise-free target `name` (a sum of its components)."""
    fn, params = shader(name)
    compiled = _compiled(fn)

    def evaluate(wi, wo):
        return compiled(params, wi, wo)

    return evaluate


@functools.cache
def _compiled(fn: Callable) -> Callable:
    """jax.jit of a recipe's shader, shared by the recipes of the same component models (params are arguments)."""
    return jax.jit(fn)


@functools.lru_cache(maxsize=64)
def _noise_table(name: str, seed: int):
    key = jax.random.PRNGKey(seed)
    key = jax.random.fold_in(key, zlib.crc32(name.encode()))
    return jax.random.normal(key, (N_BINS,), dtype=jnp.float64)


def _parse(spec_name: str) -> tuple[str, float, int]:
    """'NAME?noise=0.05&seed=1' -> (NAME, 0.05, 1)."""
    base, _, query = spec_name.partition("?")
    noise, seed = 0.0, 0
    for k, v in parse_qsl(query, keep_blank_values=True):
        try:
            if k == "noise":
                noise = float(v)
            elif k == "seed":
                seed = int(v)
            else:
                raise DataError(f"synthetic:{spec_name}: unknown option {k!r}; expected noise=SIGMA and/or seed=INT")
        except ValueError:
            raise DataError(f"synthetic:{spec_name}: bad value {v!r} for {k!r}") from None
    if noise < 0:
        raise DataError(f"synthetic:{spec_name}: noise must be ≥ 0, got {noise}")
    return base, noise, seed


def load(spec_name: str):
    """Materials for `synthetic:<spec_name>` ('all' or a bank name, optionally '?noise=σ&seed=s')."""
    base, noise, seed = _parse(spec_name)
    if base == "all":
        chosen = names()
    elif base == "anisotropic":
        chosen = anisotropic_names()
    elif base in RECIPES:
        chosen = [base]
    else:
        raise DataError(f"unknown synthetic target {base!r}; available: all, anisotropic, "
                        f"{', '.join(names() + anisotropic_names())}")
    out = []
    for name in chosen:
        evaluate = evaluator(name)
        sampler = None
        label = name
        if noise > 0:
            label = f"{name}~noise{noise:g}-seed{seed}"

            def sampler(mset, evaluate=evaluate, name=name):
                z = _noise_table(name, seed)[mset.index]
                return evaluate(mset.wi, mset.wo) * jnp.exp(noise * z - 0.5 * noise**2)[:, None]

        source = f"synthetic:{name}" + (f"?noise={noise:g}&seed={seed}" if noise > 0 else "")
        out.append(Material(name=label, source=source, kind="synthetic", evaluate=evaluate, sampler=sampler,
                            shader=shader(name), anisotropic=RECIPES[name].anisotropic,
                            tangent_angle=RECIPES[name].tangent_angle))
    return out


def material_class(name: str) -> str:
    """The class (diffuse / plastic / metal / fabric / paint) of a bank target."""
    return RECIPES[name.split("~", 1)[0]].material_class
