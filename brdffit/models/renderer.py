"""Renderer-native models: BRDFs defined exactly as a renderer defines a material, so that a fit exports to that
renderer without approximation (docs/export.md).

- `mitsuba-roughconductor`: Mitsuba 3's `roughconductor` plugin with `distribution="ggx"` (Mitsuba 3
  documentation, plugin reference "Rough conductor material"; Walter et al. 2007, Eqs. 20, 33, 34):

      f = specular_reflectance ⊙ D_GGX(h; α) G1(wi) G1(wo) F_conductor(wi·h; η, k) / (4 cos θi cos θo),

  separable Smith shadowing G1(w) = 1/(1 + Λ_GGX(w)) (Walter et al. 2007, Eq. 34), exact unpolarised
  conductor Fresnel with RGB η, k (`brdffit.terms.fresnel.conductor`), no diffuse term. Linear in the RGB
  `specular_reflectance` (the fitter's albedo); α, η (RGB), k (RGB) are shape params.
- `gltf-pbr`: the glTF 2.0 metallic-roughness BRDF (glTF 2.0 specification, Appendix B "BRDF
  Implementation") with KHR_materials_specular (ratified extension, "Implementation" section):

      α = roughness², Spec = D_GGX(h; α) G1(wi) G1(wo) / (4 |n·wi| |n·wo|)  (separable Smith, App. B.3.2),
      S = (1 − |wo·h|)⁵,
      dielectric_fresnel = min(0.04 · specular_color, 1) · specular + (specular − min(...) · specular) · S,
      dielectric = dielectric_fresnel · Spec + (1 − max_c dielectric_fresnel) · base_color/π,
      metal = (base_color + (1 − base_color) S) · Spec,
      f = (1 − metallic) · dielectric + metallic · metal.

  The default IOR 1.5 (F0 = 0.04) is kept; `specular_color` may exceed 1 (the product with 0.04 is clamped to
  1, as the extension says). No parameter enters linearly (Schlick's F90 and the (1 − max F) diffuse weight
  make every colour affine), so this is a plain `Model` whose `FitSpace` holds all nine coordinates; the
  engine fits it on the explicit residual (`brdffit.fit.direct`) instead of by variable projection.

Neither is in the Ngan fitted set (`fitted=False`: the report does not run them); both are fitted with
`brdffit fit --model NAME` like any other model, so that the fit is the renderer's material exactly.
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.models.base import Model, linear_model, roughness_of
from brdffit.models.microfacet import shading_frame
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.models.space import FitSpace
from brdffit.terms import fresnel as fr
from brdffit.terms import ndf as nd
from brdffit.terms import shadowing as sh

# --------------------------------------------------------------------------------------- Mitsuba 3

SPECULAR_REFLECTANCE = Param(
    "specular_reflectance", 0.0, float("inf"), 1.0, rgb=True, doc="Mitsuba specular_reflectance (RGB scale)"
)
MITSUBA_SHAPE = (
    Param("alpha", 0.001, 1.5, 0.2, doc="GGX roughness α (Mitsuba `alpha`, not perceptual roughness)"),
    Param("eta", 0.01, 10.0, 0.2, rgb=True, doc="real part η of the conductor's complex index (RGB)"),
    Param("k", 0.0, 20.0, 3.0, rgb=True, doc="extinction k of the conductor's complex index (RGB)"),
)


def ggx_separable(alpha, wi, wo):
    """(mask, D_GGX G1(wi) G1(wo) / (4 cos θi cos θo), wi·h): the GGX lobe with separable Smith shadowing
    (Walter et al. 2007, Eqs. 20, 33, 34), shape (...), 0 where masked."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    g = sh.g2_separable(nd.lambda_ggx(ci, alpha), nd.lambda_ggx(co, alpha))
    v = nd.d_ggx(h[..., 2], alpha) * g / (4.0 * ci * co)
    return m, jnp.where(m, v, 0.0), hwi


def mitsuba_roughconductor_lobe(p, wi, wo):
    """Per unit specular_reflectance: D_GGX G1 G1 F_conductor(wi·h; η, k)/(4 cos θi cos θo), (..., 3)."""
    m, v, hwi = ggx_separable(p["alpha"], wi, wo)
    f = fr.conductor(hwi[..., None], p["eta"], p["k"])
    return jnp.where(m[..., None], v[..., None] * f, 0.0)


MITSUBA_ROUGHCONDUCTOR = register(
    linear_model(
        "mitsuba-roughconductor",
        MITSUBA_SHAPE,
        mitsuba_roughconductor_lobe,
        "Mitsuba 3 roughconductor (GGX): specular_reflectance D G1 G1 F_conductor(η, k)/(4 cosθi cosθo).",
        lobe_albedos=(SPECULAR_REFLECTANCE,),
        diffuse=False,
        rgb_lobe=True,
        sampling_roughness=roughness_of("alpha"),
        space=FitSpace(
            MITSUBA_SHAPE,
            identifiable=(("alpha", 0.05, 0.6),),
            degenerate="a free RGB specular_reflectance times F(η, k) leaves one Fresnel degree of freedom per "
            "channel weakly determined: fits of its own data stop near, not at, the zero-error optimum",
        ),
        energy_conserving=True,
        fitted=False,
        tags=("renderer", "mitsuba"),
    )
)


# --------------------------------------------------------------------------------------- glTF 2.0

GLTF_PARAMS = (
    Param("base_color", 0.0, 1.0, 0.5, rgb=True, doc="glTF baseColorFactor (linear RGB)"),
    Param("metallic", 0.0, 1.0, 0.0, doc="glTF metallicFactor"),
    # roughness 0 is a perfect mirror (a delta, not a function); viewers clamp it (Filament: 0.045)
    Param("roughness", 0.03, 1.0, 0.5, doc="glTF roughnessFactor (perceptual; α = roughness², ≥ 0.03 here)"),
    Param("specular", 0.0, 1.0, 1.0, doc="KHR_materials_specular specularFactor (dielectric F90)"),
    Param("specular_color", 0.0, 25.0, 1.0, rgb=True, doc="KHR_materials_specular specularColorFactor"),
)
GLTF_DIELECTRIC_F0 = 0.04  # ((1 − ior)/(1 + ior))² at the default ior = 1.5 (glTF 2.0 App. B)


def gltf_pbr_eval(p, wi, wo):
    """The glTF 2.0 metallic-roughness BRDF with KHR_materials_specular (see the module docstring), (..., 3)."""
    m, spec, _ = ggx_separable(p["roughness"] ** 2, wi, wo)
    return _gltf_layers(p, spec, m, wi, wo)


def gltf_anisotropic_eval(p, strength, rotation):
    """The glTF BRDF above with KHR_materials_anisotropy (Khronos extension, "Anisotropy" and
    "Implementation"): in the tangent frame rotated by `rotation` (rad, counter-clockwise from the tangent x
    towards the bitangent y), the roughness along the anisotropy direction t is α_t = mix(α, 1, strength²) and
    along b it is α_b = α = roughness²; the specular lobe is D_GGX(h; α_t, α_b) · V with the extension's
    height-correlated V = 0.5 / (cos θi ‖(α_t ωo,t, α_b ωo,b, cos θo)‖ + cos θo ‖(α_t ωi,t, α_b ωi,b, cos θi)‖)
    clamped to [0, 1] (= G2/(4 cos θi cos θo), Heitz 2014 Eq. 99), Fresnel and layering as in `gltf_pbr_eval`.
    Returns f(wi, wo) -> (..., 3)."""
    from brdffit.geometry import rotate_z
    from brdffit.terms import ndf_aniso as na

    ab = p["roughness"] ** 2
    at = ab + (1.0 - ab) * strength**2

    def f(wi, wo):
        li, lo = rotate_z(wi, -rotation), rotate_z(wo, -rotation)  # into the (t, b, n) frame
        m, ci, co, h, _ = shading_frame(li, lo)

        def norm(w, c):
            return jnp.sqrt((at * w[..., 0]) ** 2 + (ab * w[..., 1]) ** 2 + c * c)

        vis = jnp.clip(0.5 / jnp.maximum(ci * norm(lo, co) + co * norm(li, ci), 1e-300), 0.0, 1.0)
        spec = jnp.where(m, na.d_ggx_aniso(h, at, ab) * vis, 0.0)
        return _gltf_layers(p, spec, m, wi, wo)

    return f


def _gltf_layers(p, spec, m, wi, wo):
    """The glTF layering of a specular lobe `spec` (D·V, shape (...)): Schlick Fresnel with KHR_materials_specular's
    F0, F90, the (1 − max F)-weighted diffuse and the metal branch (module docstring), (..., 3)."""
    # App. B uses VdotH; for the reflection half vector wo·h = wi·h
    _, _, _, h, hwo = shading_frame(wo, wi)
    s5 = ((1.0 - hwo) ** 5)[..., None]
    c = p["base_color"]
    f0 = jnp.minimum(GLTF_DIELECTRIC_F0 * p["specular_color"], 1.0) * p["specular"]
    fd = f0 + (p["specular"] - f0) * s5
    dielectric = fd * spec[..., None] + (1.0 - jnp.max(fd, axis=-1, keepdims=True)) * c / jnp.pi
    metal = (c + (1.0 - c) * s5) * spec[..., None]
    f = (1.0 - p["metallic"]) * dielectric + p["metallic"] * metal
    return jnp.where(m[..., None], f, 0.0)


GLTF_PBR = register(
    Model(
        name="gltf-pbr",
        params=GLTF_PARAMS,
        eval_fn=gltf_pbr_eval,
        summary="glTF 2.0 metallic-roughness BRDF (App. B) with KHR_materials_specular; α = roughness².",
        reciprocal=True,
        energy_conserving=False,
        fitted=False,
        tags=("renderer", "gltf"),
        sampling_roughness=lambda p: float(jnp.mean(jnp.asarray(p["roughness"]))) ** 2,
        space=FitSpace(
            GLTF_PARAMS,
            # the recovery draws (tests/test_registry.py): a lobe wider than the θh bins, a real mix of the
            # metal and dielectric branches, an unclamped dielectric F0 (0.04·specular_color < 1)
            identifiable=(("base_color", 0.1, 0.9), ("metallic", 0.2, 0.8), ("roughness", 0.25, 0.9),
                          ("specular", 0.3, 0.9), ("specular_color", 0.5, 15.0)),
            degenerate="base_color, metallic, specular and specular_color all set the per-channel Fresnel curve "
            "(F0, F90) and the diffuse weight: LM can crawl along that valley and stop near, not at, the optimum "
            "(measured on its own data: 1e-5 of the RMS after 400 steps from one of three draws; a pure metal "
            "also has exact dielectric twins whose clamped F0 reaches 1)",
            grid_points=24,
            n_starts=4,
            grid_bins=4,
        ),
    )
)
