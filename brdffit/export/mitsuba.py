"""Mitsuba 3 XML: one root `<bsdf>` per fit (docs/export.md, "Mitsuba 3").

Forms (Mitsuba 3 plugin reference; `evaluate` transcribes each plugin's `eval`, tested against Mitsuba's own):
- `lambert` → `diffuse` (reflectance = kd): exact.
- `mitsuba-roughconductor`, `microfacet:ggx:smith-separable:conductor` → `roughconductor` (ggx, alpha, RGB eta
  and k, specular_reflectance): exact.
- `ggx`, `beckmann` → `blendbsdf` (weight w) of `diffuse` (reflectance kd/(1 − w)) and `roughconductor`
  (specular_reflectance ks/w, eta = (1 + √f0)/(1 − √f0), k = 0, so that its Fresnel is the exact dielectric
  one with F(0) = f0): the blend is the sum kd/π + spec. Mitsuba requires both reflectances in [0, 1], so
  w = max ks/(max kd + max ks), which fits iff max kd + max ks ≤ 1; beyond, they are clipped to 1 (noted,
  and the measured deviation shows it). Approximate: Mitsuba's Fresnel is
  exact Fresnel, ours Schlick's; Mitsuba's Smith G is separable, ours height-correlated; for `beckmann`
  Mitsuba's G1 is Walter et al. 2007's rational approximation (Eq. 27).
- `ggx-aniso`, `beckmann-aniso` → the same blend with an anisotropic `roughconductor` (alpha_u = αx along the
  tangent, alpha_v = αy; Mitsuba's u is the surface's ∂p/∂u, our x): the same approximations, G1 at the
  projected roughness (Heitz 2014, Eq. 80). Their deviation is measured on the 4-D standard set.

Any other model raises `CannotExpress`.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import jax.numpy as jnp
import numpy as np

from brdffit.export.base import CannotExpress, Exported, rgb
from brdffit.models.microfacet import shading_frame
from brdffit.terms import fresnel as fr
from brdffit.terms import ndf as nd
from brdffit.terms import ndf_aniso as na

EXTENSION = "xml"
MITSUBA_VERSION = "3.0.0"
EXACT_CONDUCTOR = ("mitsuba-roughconductor", "microfacet:ggx:smith-separable:conductor")
MODELS = ("lambert",) + EXACT_CONDUCTOR + ("ggx", "beckmann", "ggx-aniso", "beckmann-aniso")
F0_MAX = 0.999  # f0 → η = (1 + √f0)/(1 − √f0) is infinite at 1


def beckmann_g1_walter(cos_t, alpha):
    """Mitsuba's Beckmann G1: Walter et al. 2007, Eq. 27's rational approximation in a = 1/(α tan θ):
    (3.535 a + 2.181 a²)/(1 + 2.276 a + 2.577 a²) for a < 1.6, else 1."""
    c = jnp.clip(cos_t, 1e-12, 1.0)
    a = c / (alpha * jnp.sqrt(jnp.maximum(1e-300, 1.0 - c * c)))
    return jnp.where(a >= 1.6, 1.0, (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a))


def roughconductor_eval(distribution, alpha, eta, k, specular_reflectance):
    """Mitsuba 3 `roughconductor` eval / cos θo: R ⊙ D(h) G1(wi) G1(wo) F_conductor(wi·h; η, k)/(4 cos θi cos θo)
    (Mitsuba's MicrofacetDistribution: GGX exact Smith G1, Beckmann G1 by Walter's rational fit). `alpha` a
    number, or (alpha_u, alpha_v) for the anisotropic form (D of Heitz 2014 Eqs. 83, 85; G1 at α(ω))."""
    eta, k, r = (jnp.asarray(rgb(x)) for x in (eta, k, specular_reflectance))
    aniso = isinstance(alpha, tuple)
    au, av = alpha if aniso else (alpha, alpha)

    def d_and_g(wi, wo, h, ci, co):
        if not aniso:
            if distribution == "ggx":
                g = 1.0 / ((1.0 + nd.lambda_ggx(ci, alpha)) * (1.0 + nd.lambda_ggx(co, alpha)))
                return nd.d_ggx(h[..., 2], alpha), g
            return nd.d_beckmann(h[..., 2], alpha), beckmann_g1_walter(ci, alpha) * beckmann_g1_walter(co, alpha)
        if distribution == "ggx":
            g = 1.0 / ((1.0 + na.lambda_ggx_aniso(wi, au, av)) * (1.0 + na.lambda_ggx_aniso(wo, au, av)))
            return na.d_ggx_aniso(h, au, av), g

        def g1(w, c):  # Walter's rational G1 at the projected roughness α(ω) = √(projected_a2s2 / sin²θ)
            s2 = jnp.maximum(1.0 - c * c, 1e-300)
            return beckmann_g1_walter(c, jnp.where(s2 > 1e-300, jnp.sqrt(na.projected_a2s2(w, au, av) / s2), au))

        return na.d_beckmann_aniso(h, au, av), g1(wi, ci) * g1(wo, co)

    def f(wi, wo):
        m, ci, co, h, hwi = shading_frame(wi, wo)
        d, g = d_and_g(wi, wo, h, ci, co)
        v = (d * g / (4.0 * ci * co))[..., None] * fr.conductor(hwi[..., None], eta, k) * r
        return jnp.where(m[..., None], v, 0.0)

    return f


def diffuse_eval(reflectance):
    """Mitsuba 3 `diffuse`: ρ/π above the horizon."""
    rho = jnp.asarray(rgb(reflectance))

    def f(wi, wo):
        up = (wi[..., 2] > 0) & (wo[..., 2] > 0)
        return jnp.where(up[..., None], rho / jnp.pi, 0.0)

    return f


def _rgb_param(name, value):
    return ("rgb", name, ", ".join(repr(v) for v in rgb(value)))


def _conductor_spec(distribution, alpha, eta, k, refl):
    if isinstance(alpha, tuple):
        rough = [("float", "alpha_u", repr(float(alpha[0]))), ("float", "alpha_v", repr(float(alpha[1])))]
    else:
        rough = [("float", "alpha", repr(float(alpha)))]
    return {
        "type": "roughconductor",
        "params": [
            ("string", "distribution", distribution),
            *rough,
            _rgb_param("eta", eta),
            _rgb_param("k", k),
            _rgb_param("specular_reflectance", refl),
        ],
    }


def _blend_weight(kd, ks):
    """(w, diffuse reflectance, specular reflectance, clipped) of the blendbsdf (1 − w)·diffuse + w·conductor
    that is kd/π + ks·lobe: reflectances kd/(1 − w) and ks/w, which Mitsuba requires in [0, 1] — possible iff
    max kd + max ks ≤ 1, with w = max ks/(max kd + max ks). Otherwise the same w and reflectances clipped to 1
    (`clipped`; the export's measured max_rel_dev then shows the difference)."""
    a, b = float(np.max(kd)), float(np.max(ks))
    if a + b <= 0:
        return 0.5, kd, ks, False
    w = b / (a + b)
    refl_d = kd / (1.0 - w) if w < 1 else np.zeros(3)
    refl_s = ks / w if w > 0 else np.zeros(3)
    clipped = bool(np.max(refl_d) > 1 or np.max(refl_s) > 1)
    return w, np.minimum(refl_d, 1.0), np.minimum(refl_s, 1.0), clipped


def express(model_name: str, params: dict) -> Exported:
    """The Mitsuba BSDF for a fit (see the module docstring)."""
    p = {k: np.asarray(v, np.float64) for k, v in params.items()}
    if model_name == "lambert":
        spec = {"type": "diffuse", "params": [_rgb_param("reflectance", p["kd"])]}
        return Exported(spec, diffuse_eval(p["kd"]))
    if model_name in EXACT_CONDUCTOR:
        refl = p["specular_reflectance"] if "specular_reflectance" in p else p["ks"]
        alpha = float(np.mean(p["alpha"]))
        spec = _conductor_spec("ggx", alpha, p["eta"], p["k"], refl)
        return Exported(spec, roughconductor_eval("ggx", alpha, p["eta"], p["k"], refl))
    if model_name in ("ggx", "beckmann", "ggx-aniso", "beckmann-aniso"):
        distribution = model_name.removesuffix("-aniso")
        if model_name.endswith("-aniso"):
            alpha = (float(np.mean(p["alpha_x"])), float(np.mean(p["alpha_y"])))
        else:
            alpha = float(np.mean(p["alpha"]))
        s = np.sqrt(np.clip(float(np.mean(p["f0"])), 0.0, F0_MAX))
        eta = (1.0 + s) / (1.0 - s)
        kd, ks = np.asarray(rgb(p["kd"])), np.asarray(rgb(p["ks"]))
        w, refl_d, refl_s, clipped = _blend_weight(kd, ks)
        conductor = _conductor_spec(distribution, alpha, eta, 0.0, refl_s)
        diffuse = {"type": "diffuse", "params": [_rgb_param("reflectance", refl_d)]}
        spec = {"type": "blendbsdf", "params": [("float", "weight", repr(w))], "children": [diffuse, conductor]}
        d_eval = diffuse_eval(refl_d)
        c_eval = roughconductor_eval(distribution, alpha, eta, 0.0, refl_s)

        def blend(wi, wo):  # Mitsuba blendbsdf: (1 − w) first + w second
            return (1.0 - w) * d_eval(wi, wo) + w * c_eval(wi, wo)

        notes = (
            "Schlick Fresnel -> exact dielectric Fresnel with eta from f0 (F90 = 1, ours ks)",
            "height-correlated Smith G2 -> Mitsuba's separable G1 G1",
        ) + (("kd + ks > 1: the blend's reflectances clipped to Mitsuba's [0, 1]",) if clipped else ())
        return Exported(spec, blend, notes)
    raise CannotExpress(f"format mitsuba cannot express model {model_name!r}; it can express: {', '.join(MODELS)}")


def _element(spec: dict, indent: str, root_attrs: str = "", bsdf_id: str | None = None) -> list[str]:
    attrs = f" type={quoteattr(spec['type'])}" + (f" id={quoteattr(bsdf_id)}" if bsdf_id else "") + root_attrs
    lines = [f"{indent}<bsdf{attrs}>"]
    for tag, name, value in spec.get("params", []):
        lines.append(f"{indent}    <{tag} name={quoteattr(name)} value={quoteattr(value)}/>")
    for child in spec.get("children", []):
        lines.extend(_element(child, indent + "    "))
    lines.append(f"{indent}</bsdf>")
    return lines


def to_xml(exported: Exported, name: str) -> str:
    """The XML text: one root `<bsdf version="3.0.0" id=NAME>` element."""
    head = f"<!-- brdffit export: {name} (docs/export.md) -->"
    body = _element(exported.spec, "", f" version={quoteattr(MITSUBA_VERSION)}", bsdf_id=name)
    return "\n".join(['<?xml version="1.0" encoding="utf-8"?>', head] + body) + "\n"


def write(path, exported: Exported, name: str) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(to_xml(exported, name))
