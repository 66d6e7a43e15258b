"""Anisotropic models: `ward-aniso`, `ggx-aniso`, `beckmann-aniso`, `ashikhmin-shirley-aniso`, `student-t-aniso`.

Directions are in the local frame (x the tangent, y the bitangent, z the normal); the roughness along x is
`alpha_x` (AS: exponent `nu`), along y `alpha_y` (`nv`). Each model's specular lobe reduces exactly to its
isotropic sibling's (`counterparts` ("isotropic", M)) when the two are equal (tests/test_models_aniso.py).
Every one is invariant under the rotation by π about the normal (the symmetry the 4-D measurement set's φh half
range uses, docs/metric.md).

- `ward-aniso` (Ward 1992, "Measuring and modeling anisotropic reflection", SIGGRAPH, Eq. 5b):
  kd/π + ks exp(−tan²θh (cos²φh/αx² + sin²φh/αy²)) / (4π αx αy √(cos θi cos θo)); sibling `ward`.
- `ggx-aniso`, `beckmann-aniso` (Walter et al. 2007 Eq. 20 with the anisotropic D and exact Smith Λ of Heitz
  2014 Eqs. 80, 83–86, `brdffit.terms.ndf_aniso`): kd/π + ks D G2 F(f0, h·wi) / (4 cos θi cos θo),
  G2 = 1/(1 + Λ(wi) + Λ(wo)) height-correlated (Heitz 2014, Eq. 99), Schlick F; siblings `ggx`, `beckmann`.
- `ashikhmin-shirley-aniso` (Ashikhmin & Shirley 2000, "An anisotropic Phong BRDF model", JGT 5(2), Eqs. 4–5),
  with the paper's coupled diffuse term instead of a Lambertian one:
      rd · 28/(23π) (1 − rs) (1 − (1 − cos θi/2)⁵) (1 − (1 − cos θo/2)⁵)
    + ks · √((nu + 1)(nv + 1))/(8π) · (n·h)^((nu h_x² + nv h_y²)/(1 − h_z²)) F(rs, h·wi) / ((h·wi) max(cos θi, cos θo)),
  F Schlick with F0 = rs. The specular lobe at nu = nv = n is `ashikhmin-shirley`'s; the diffuse term is not
  Ngan et al.'s Lambertian kd, so the whole model equals its sibling only in the lobe.
- `student-t-aniso` (Ribardière et al. 2017 with the anisotropic slope form, `ndf_aniso.d_student_t_aniso`):
  kd/π + ks D_t G1(wi) G1(wo) F_Cook(η, h·wi) / (4 cos θi cos θo), exact Λ; sibling `student-t`.
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.models.base import KS, linear_model
from brdffit.models.microfacet import F0, shading_frame
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.models.student_t import ETA, GAMMA, cook_fresnel
from brdffit.terms import fresnel as fr
from brdffit.terms import ndf_aniso as na
from brdffit.terms import shadowing as sh


def _rgb(x):
    return jnp.broadcast_to(x[..., None], x.shape + (3,))


def _narrow_roughness(a: str, b: str):
    """`sampling_roughness` (an isotropic GGX α for the renderer's importance sampling and the tests' quadrature
    breakpoints): the smaller of the two, so that the narrow direction of the lobe is resolved (the wide one is
    then sampled more narrowly than it needs, which costs variance, not bias)."""

    def alpha(params: dict) -> float:
        return float(min(jnp.mean(jnp.asarray(params[a])), jnp.mean(jnp.asarray(params[b]))))

    return alpha


def _axes(a: str, b: str):
    """`roughness_axes`: the two roughnesses."""

    def axes(params: dict) -> tuple[float, float]:
        return float(jnp.mean(jnp.asarray(params[a]))), float(jnp.mean(jnp.asarray(params[b])))

    return axes


def _exponent_axes(params: dict) -> tuple[float, float]:
    """`roughness_axes` of the AS lobe: √(2/(n + 2)) of each exponent."""
    return tuple(float(jnp.sqrt(2.0 / (jnp.mean(jnp.asarray(params[k])) + 2.0))) for k in ("nu", "nv"))


def _narrow_exponent(params: dict) -> float:
    """`sampling_roughness` of the AS lobe: the equivalent α √(2/(n + 2)) of the larger exponent."""
    n = float(max(jnp.mean(jnp.asarray(params["nu"])), jnp.mean(jnp.asarray(params["nv"]))))
    return float(jnp.sqrt(2.0 / (n + 2.0)))


ALPHA_X = Param("alpha_x", 0.001, 1.5, 0.1, doc="roughness along the tangent x")
ALPHA_Y = Param("alpha_y", 0.001, 1.5, 0.3, doc="roughness along the bitangent y")
WARD_X = Param("alpha_x", 0.001, 1.0, 0.1, doc="RMS slope along the tangent x (Ward 1992)")
WARD_Y = Param("alpha_y", 0.001, 1.0, 0.3, doc="RMS slope along the bitangent y (Ward 1992)")
ROUGH = (("alpha_x", 0.03, 0.6), ("alpha_y", 0.03, 0.6))


# ------------------------------------------------------------------------------------------------ ward


def ward_aniso_lobe(p, wi, wo):
    """exp(−(h_x²/αx² + h_y²/αy²)/h_z²) / (4π αx αy √(cos θi cos θo)) (Ward 1992, Eq. 5b), the exponent
    guarded where it underflows (`ndf_aniso.d_beckmann_aniso` style)."""
    m, ci, co, h, _ = shading_frame(wi, wo)
    ax, ay = p["alpha_x"], p["alpha_y"]
    e = -na.stretched_u(h, ax, ay) / (h[..., 2] ** 2)
    live = m & (e > -745.0)
    v = jnp.exp(jnp.where(live, e, 0.0)) / (4.0 * jnp.pi * ax * ay * jnp.sqrt(ci * co))
    return _rgb(jnp.where(live, v, 0.0))


WARD_ANISO = register(
    linear_model(
        "ward-aniso",
        (WARD_X, WARD_Y),
        ward_aniso_lobe,
        "Ward 1992 anisotropic: kd/π + ks exp(−tan²θh(cos²φh/αx² + sin²φh/αy²))/(4π αx αy √(cosθi cosθo)).",
        sampling_roughness=_narrow_roughness("alpha_x", "alpha_y"),
        roughness_axes=_axes("alpha_x", "alpha_y"),
        identifiable=ROUGH,
        counterparts=(("isotropic", "ward"),),
        tags=("anisotropic",),
        anisotropic=True,
    )
)


# ------------------------------------------------------------------------------------ GGX and Beckmann


def _smith_aniso_lobe(d_fn, lam_fn):
    def lobe(p, wi, wo):
        m, ci, co, h, hwi = shading_frame(wi, wo)
        ax, ay = p["alpha_x"], p["alpha_y"]
        g = sh.g2_height_correlated(lam_fn(wi, ax, ay), lam_fn(wo, ax, ay))
        v = d_fn(h, ax, ay) * g * fr.schlick(p["f0"], hwi) / (4.0 * ci * co)
        return _rgb(jnp.where(m, v, 0.0))

    return lobe


ggx_aniso_lobe = _smith_aniso_lobe(na.d_ggx_aniso, na.lambda_ggx_aniso)
ggx_aniso_lobe.__doc__ = """D_GGX(h; αx, αy) G2 F(f0, h·wi) / (4 cos θi cos θo), G2 = 1/(1 + Λ(wi) + Λ(wo))
(Heitz 2014 Eqs. 85–86, 99; Schlick F)."""
beckmann_aniso_lobe = _smith_aniso_lobe(na.d_beckmann_aniso, na.lambda_beckmann_aniso)
beckmann_aniso_lobe.__doc__ = """D_Beckmann(h; αx, αy) G2 F(f0, h·wi) / (4 cos θi cos θo), exact anisotropic Λ
(Heitz 2014 Eqs. 83–84, 99; Schlick F)."""

GGX_ANISO = register(
    linear_model(
        "ggx-aniso",
        (ALPHA_X, ALPHA_Y, F0),
        ggx_aniso_lobe,
        "anisotropic GGX: kd/π + ks D_GGX(αx, αy) G2 F(f0, h·wi)/(4 cosθi cosθo), exact Λ, correlated G2.",
        energy_conserving=True,
        sampling_roughness=_narrow_roughness("alpha_x", "alpha_y"),
        roughness_axes=_axes("alpha_x", "alpha_y"),
        identifiable=ROUGH + (("f0", 0.02, 0.9),),
        furnace_params=(("f0", 1.0),),
        counterparts=(("isotropic", "ggx"),),
        tags=("anisotropic",),
        anisotropic=True,
    )
)
BECKMANN_ANISO = register(
    linear_model(
        "beckmann-aniso",
        (ALPHA_X, ALPHA_Y, F0),
        beckmann_aniso_lobe,
        "anisotropic Beckmann: kd/π + ks D_Beckmann(αx, αy) G2 F(f0, h·wi)/(4 cosθi cosθo), exact Λ.",
        energy_conserving=True,
        sampling_roughness=_narrow_roughness("alpha_x", "alpha_y"),
        roughness_axes=_axes("alpha_x", "alpha_y"),
        identifiable=ROUGH + (("f0", 0.02, 0.9),),
        furnace_params=(("f0", 1.0),),
        counterparts=(("isotropic", "beckmann"),),
        tags=("anisotropic",),
        anisotropic=True,
    )
)


# -------------------------------------------------------------------------------- Ashikhmin-Shirley


def _log1m_over(x):
    """ln(1 − x)/x for x ∈ [0, 1), −1 at x = 0 (series below 1e-4)."""
    small = x < 1e-4
    xs = jnp.where(small, 0.5, x)
    return jnp.where(small, -1.0 - x / 2.0 - x * x / 3.0, jnp.log1p(-xs) / xs)


def as_aniso_specular(p, wi, wo):
    """√((nu+1)(nv+1))/(8π) (n·h)^((nu h_x² + nv h_y²)/(1 − h_z²)) F(rs, h·wi) / ((h·wi) max(cos θi, cos θo))
    (Ashikhmin & Shirley 2000, Eq. 4). The power is exp(½ (nu h_x² + nv h_y²) · ln(1 − s²)/s²), s² = h_x² + h_y²
    (ln h_z = ½ ln(1 − s²)), which stays finite at h = n, where it is 1."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    nu, nv = p["nu"], p["nv"]
    s2 = h[..., 0] ** 2 + h[..., 1] ** 2
    e = 0.5 * (nu * h[..., 0] ** 2 + nv * h[..., 1] ** 2) * _log1m_over(s2)
    v = jnp.sqrt((nu + 1.0) * (nv + 1.0)) / (8.0 * jnp.pi) * jnp.exp(jnp.maximum(e, -745.0))
    v = v * fr.schlick(p["rs"], hwi) / (hwi * jnp.maximum(ci, co))
    return _rgb(jnp.where(m & (e > -745.0), v, 0.0))


def as_diffuse(p, wi, wo):
    """28/(23π) (1 − rs) (1 − (1 − cos θi/2)⁵) (1 − (1 − cos θo/2)⁵) (Ashikhmin & Shirley 2000, Eq. 5), per
    unit diffuse reflectance rd."""
    m, ci, co, _, _ = shading_frame(wi, wo)
    v = 28.0 / (23.0 * jnp.pi) * (1.0 - p["rs"]) * (1.0 - (1.0 - ci / 2.0) ** 5) * (1.0 - (1.0 - co / 2.0) ** 5)
    return _rgb(jnp.where(m, v, 0.0))


def as_aniso_lobes(p, wi, wo):
    """The diffuse term and the specular lobe, (2, ..., 3), scaled by `rd` and `ks`."""
    return jnp.stack([as_diffuse(p, wi, wo), as_aniso_specular(p, wi, wo)])


NU = Param("nu", 0.5, 1e6, 20.0, doc="Phong exponent along the tangent x")
NV = Param("nv", 0.5, 1e6, 200.0, doc="Phong exponent along the bitangent y")
RS = Param("rs", 0.0, 1.0, 0.5, doc="specular reflectance at normal incidence (Schlick F0)")
RD = Param("rd", 0.0, float("inf"), 0.2, rgb=True, doc="diffuse reflectance of the coupled diffuse term")

AS_ANISO = register(
    linear_model(
        "ashikhmin-shirley-aniso",
        (NU, NV, RS),
        as_aniso_lobes,
        "Ashikhmin-Shirley 2000 anisotropic: rd·28/(23π)(1 − rs)(1 − (1 − cosθi/2)⁵)(1 − (1 − cosθo/2)⁵) + "
        "ks √((nu+1)(nv+1))/(8π) (n·h)^e F(rs, h·wi)/((h·wi) max(cosθi, cosθo)).",
        lobe_albedos=(RD, KS),
        diffuse=False,
        sampling_roughness=_narrow_exponent,
        roughness_axes=_exponent_axes,
        identifiable=(("nu", 5.0, 2000.0), ("nv", 5.0, 2000.0), ("rs", 0.02, 0.9)),
        counterparts=(("isotropic", "ashikhmin-shirley"),),
        tags=("anisotropic",),
        anisotropic=True,
    )
)


# ------------------------------------------------------------------------------------------ Student-t


def student_t_aniso_lobe(p, wi, wo):
    """D_t(h; αx, αy, γ) G1(wi) G1(wo) F_Cook(η, h·wi) / (4 cos θi cos θo), the separable Smith G with the
    exact anisotropic Λ (`ndf_aniso.lambda_student_t_aniso`)."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    ax, ay, g = p["alpha_x"], p["alpha_y"], p["gamma"]
    d = na.d_student_t_aniso(h, ax, ay, g)
    g2 = sh.g2_separable(na.lambda_student_t_aniso(wi, ax, ay, g), na.lambda_student_t_aniso(wo, ax, ay, g))
    v = d * g2 * cook_fresnel(p["eta"], hwi) / (4.0 * ci * co)
    return _rgb(jnp.where(m, v, 0.0))


STUDENT_T_ANISO = register(
    linear_model(
        "student-t-aniso",
        (ALPHA_X, ALPHA_Y, GAMMA, ETA),
        student_t_aniso_lobe,
        "anisotropic Student-t (Ribardière et al. 2017): kd/π + ks D_t(αx, αy, γ) G1 G1 F_Cook(η)/(4 cosθi cosθo).",
        energy_conserving=True,
        sampling_roughness=_narrow_roughness("alpha_x", "alpha_y"),
        roughness_axes=_axes("alpha_x", "alpha_y"),
        identifiable=ROUGH + (("gamma", 1.7, 6.0), ("eta", 1.2, 3.0)),
        counterparts=(("isotropic", "student-t"),),
        tags=("anisotropic",),
        anisotropic=True,
        eval_cost=10.0,
    )
)
