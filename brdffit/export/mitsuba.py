"""Mitsuba 3 XML: one root `<bsdf>` per fit (docs/export.md, "Mitsuba 3").

Forms (Mitsuba 3 plugin reference; `evaluate` transcribes each plugin's `eval`, tested against Mitsuba's own):
- `lambert` → `diffuse` (reflectance = kd): exact.
- `mitsuba-roughconductor`, `microfacet:ggx:smith-separable:conductor` → `roughconductor` (ggx, alpha, RGB eta
  and k, specular_reflectance): exact.
- `ggx`, `beckmann` → `blendbsdf` (weight ½) of `diffuse` (reflectance 2 kd) and `roughconductor`
  (specular_reflectance 2 ks, eta = (1 + √f0)/(1 − √f0), k = 0, so that its Fresnel is the exact dielectric
  one with F(0) = f0): the ½ blend of doubled parts is the sum kd/π + spec. Approximate: Mitsuba's Fresnel is
  exact Fresnel, ours Schlick's; Mitsuba's Smith G is separable, ours height-correlated; for `beckmann`
  Mitsuba's G1 is Walter et al. 2007's rational approximation (Eq. 27).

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

EXTENSION = "xml"
MITSUBA_VERSION = "3.0.0"
EXACT_CONDUCTOR = ("mitsuba-roughconductor", "microfacet:ggx:smith-separable:conductor")
MODELS = ("lambert",) + EXACT_CONDUCTOR + ("ggx", "beckmann")
F0_MAX = 0.999  # f0 → η = (1 + √f0)/(1 − √f0) is infinite at 1


def beckmann_g1_walter(cos_t, alpha):
    """Mitsuba's Beckmann G1: Walter et al. 2007, Eq. 27's rational approximation in a = 1/(α tan θ):
    (3.535 a + 2.181 a²)/(1 + 2.276 a + 2.577 a²) for a < 1.6, else 1."""
    c = jnp.clip(cos_t, 1e-12, 1.0)
    a = c / (alpha * jnp.sqrt(jnp.maximum(1e-300, 1.0 - c * c)))
    return jnp.where(a >= 1.6, 1.0, (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a))


def roughconductor_eval(distribution, alpha, eta, k, specular_reflectance):
    """Mitsuba 3 `roughconductor` eval / cos θo: R ⊙ D(h) G1(wi) G1(wo) F_conductor(wi·h; η, k)/(4 cos θi cos θo)
    (Mitsuba's MicrofacetDistribution: GGX exact Smith G1, Beckmann G1 by Walter's rational fit)."""
    eta, k, r = (jnp.asarray(rgb(x)) for x in (eta, k, specular_reflectance))

    def f(wi, wo):
        m, ci, co, h, hwi = shading_frame(wi, wo)
        if distribution == "ggx":
            d = nd.d_ggx(h[..., 2], alpha)
            g = 1.0 / ((1.0 + nd.lambda_ggx(ci, alpha)) * (1.0 + nd.lambda_ggx(co, alpha)))
        else:
            d = nd.d_beckmann(h[..., 2], alpha)
            g = beckmann_g1_walter(ci, alpha) * beckmann_g1_walter(co, alpha)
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
    return {
        "type": "roughconductor",
        "params": [
            ("string", "distribution", distribution),
            ("float", "alpha", repr(float(alpha))),
            _rgb_param("eta", eta),
            _rgb_param("k", k),
            _rgb_param("specular_reflectance", refl),
        ],
    }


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
    if model_name in ("ggx", "beckmann"):
        alpha = float(np.mean(p["alpha"]))
        s = np.sqrt(np.clip(float(np.mean(p["f0"])), 0.0, F0_MAX))
        eta = (1.0 + s) / (1.0 - s)
        conductor = _conductor_spec(model_name, alpha, eta, 0.0, 2.0 * p["ks"])
        diffuse = {"type": "diffuse", "params": [_rgb_param("reflectance", 2.0 * p["kd"])]}
        spec = {"type": "blendbsdf", "params": [("float", "weight", "0.5")], "children": [diffuse, conductor]}
        d_eval = diffuse_eval(2.0 * p["kd"])
        c_eval = roughconductor_eval(model_name, alpha, eta, 0.0, 2.0 * p["ks"])

        def blend(wi, wo):  # Mitsuba blendbsdf: (1 − w) first + w second
            return 0.5 * d_eval(wi, wo) + 0.5 * c_eval(wi, wo)

        notes = (
            "Schlick Fresnel -> exact dielectric Fresnel with eta from f0 (F90 = 1, ours ks)",
            "height-correlated Smith G2 -> Mitsuba's separable G1 G1",
        )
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
