"""MaterialX (1.38+, written as the installed library's version) documents of standard pbrlib nodes only:
`oren_nayar_diffuse_bsdf`, `generalized_schlick_bsdf`, `conductor_bsdf`, combined with `add` / `multiply`,
into a `surface` shader and a `surfacematerial` (docs/export.md, "MaterialX").

The MaterialX Physically Based Shading Nodes specification (pbrlib) defines, with α = the `roughness` input
(vector2, α not perceptual roughness) and the GGX distribution with height-correlated Smith masking-shadowing
G2 = 1/(1 + Λ(wi) + Λ(wo)) (its reference shaders' mx_ggx_smith_G2, which also clamp α to ≤ 1):
- oren_nayar_diffuse_bsdf(color, roughness 0) = color/π (Lambert);
- generalized_schlick_bsdf = D G2 F / (4 cos θi cos θo), F = color0 + (color90 − color0)(1 − wi·h)^exponent
  (color82 = 1: no F82 tint);
- conductor_bsdf = D G2 F_conductor(ior, extinction) / (4 cos θi cos θo);
- add = the sum of two BSDFs; multiply (BSDF × color3) scales one.

Forms: `lambert` → oren_nayar(kd, 0) (exact); `ggx` and `microfacet` (ggx / smith-correlated / schlick) →
add(oren_nayar(kd), generalized_schlick(color0 = ks·f0, color90 = ks, exponent 5, roughness α)) — exact (our
ks·Schlick(f0) has F0 = ks·f0 and F90 = ks, which generalized Schlick expresses); `ggx-aniso` → the same with
roughness (αx, αy) — exact: pbrlib's GGX is anisotropic in the node's tangent frame (roughness.x along the
`tangent` input, by default the geometry's tangent), with Λ at the projected roughness; `mitsuba-roughconductor`
→ multiply(conductor_bsdf(η, k, α), specular_reflectance): approximate (MaterialX's G2 is height-correlated,
Mitsuba's separable). The reference GLSL/OSL shaders add a multiple-scattering energy compensation to the
microfacet nodes; the deviation reported is against the specification's single-scattering definition.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from brdffit.export.base import CannotExpress, Exported, rgb
from brdffit.export.mitsuba import diffuse_eval
from brdffit.models.microfacet import shading_frame
from brdffit.terms import fresnel as fr
from brdffit.terms import ndf as nd
from brdffit.terms import shadowing as sh

EXTENSION = "mtlx"
MODELS = ("lambert", "ggx", "microfacet", "ggx-aniso", "mitsuba-roughconductor")
ALPHA_MAX = 1.0  # MaterialX's reference shaders clamp α into [ε, 1]


def _correlated(alpha, wi, wo):
    """(mask, D G2 / (4 cos θi cos θo), h·wi) of pbrlib's GGX at `alpha` (a number) or (αx, αy) — the
    anisotropic D and the Smith Λ at the projected roughness (Heitz 2014, Eqs. 80, 85–86), α clamped to ≤ 1."""
    m, ci, co, h, hwi = shading_frame(wi, wo)
    if isinstance(alpha, tuple):
        from brdffit.terms import ndf_aniso as na

        ax, ay = (jnp.clip(a, 1e-6, ALPHA_MAX) for a in alpha)
        g = sh.g2_height_correlated(na.lambda_ggx_aniso(wi, ax, ay), na.lambda_ggx_aniso(wo, ax, ay))
        return m, jnp.where(m, na.d_ggx_aniso(h, ax, ay) * g / (4.0 * ci * co), 0.0), hwi
    a = jnp.clip(alpha, 1e-6, ALPHA_MAX)
    g = sh.g2_height_correlated(nd.lambda_ggx(ci, a), nd.lambda_ggx(co, a))
    return m, jnp.where(m, nd.d_ggx(h[..., 2], a) * g / (4.0 * ci * co), 0.0), hwi


def schlick_bsdf_eval(color0, color90, exponent, alpha):
    c0, c90 = jnp.asarray(rgb(color0)), jnp.asarray(rgb(color90))

    def f(wi, wo):
        m, v, hwi = _correlated(alpha, wi, wo)
        fres = c0 + (c90 - c0) * ((1.0 - hwi) ** exponent)[..., None]
        return jnp.where(m[..., None], v[..., None] * fres, 0.0)

    return f


def conductor_bsdf_eval(ior, extinction, alpha, scale):
    n, k, s = (jnp.asarray(rgb(x)) for x in (ior, extinction, scale))

    def f(wi, wo):
        m, v, hwi = _correlated(alpha, wi, wo)
        return jnp.where(m[..., None], v[..., None] * fr.conductor(hwi[..., None], n, k) * s, 0.0)

    return f


def _node(category, name, inputs, kind="BSDF"):
    return {"category": category, "name": name, "type": kind, "inputs": inputs}


def _diffuse_node(kd):
    return _node("oren_nayar_diffuse_bsdf", "diffuse", {"color": ("color3", rgb(kd)), "roughness": ("float", 0.0)})


def express(model_name: str, params: dict) -> Exported:
    p = {k: np.asarray(v, np.float64) for k, v in params.items()}
    if model_name == "lambert":
        return Exported({"nodes": [_diffuse_node(p["kd"])], "out": "diffuse"}, diffuse_eval(p["kd"]))
    if model_name in ("ggx", "microfacet", "ggx-aniso"):
        if model_name == "ggx-aniso":
            alpha = (float(np.mean(p["alpha_x"])), float(np.mean(p["alpha_y"])))
            rough, top = list(alpha), max(alpha)
        else:
            alpha = float(np.mean(p["alpha"]))
            rough, top = [alpha, alpha], alpha
        ks = np.broadcast_to(p["ks"], (3,))
        c0, c90 = ks * p["f0"], ks
        spec = _node(
            "generalized_schlick_bsdf",
            "specular",
            {
                "color0": ("color3", rgb(c0)),
                "color82": ("color3", [1.0, 1.0, 1.0]),
                "color90": ("color3", rgb(c90)),
                "exponent": ("float", 5.0),
                "roughness": ("vector2", rough),
            },
        )
        spec_eval = schlick_bsdf_eval(c0, c90, 5.0, alpha)
        notes = () if top <= ALPHA_MAX else (f"alpha {top:.4g} > 1 is clamped to 1 by MaterialX shaders",)
        if model_name == "microfacet":
            return Exported({"nodes": [spec], "out": "specular"}, spec_eval, notes)
        kd = p["kd"]
        total = _node("add", "sum", {"in1": ("BSDF", "diffuse"), "in2": ("BSDF", "specular")})
        d_eval = diffuse_eval(kd)
        return Exported(
            {"nodes": [_diffuse_node(kd), spec, total], "out": "sum"},
            lambda wi, wo: d_eval(wi, wo) + spec_eval(wi, wo),
            notes,
        )
    if model_name == "mitsuba-roughconductor":
        alpha = float(np.mean(p["alpha"]))
        cond = _node(
            "conductor_bsdf",
            "conductor",
            {
                "ior": ("color3", rgb(p["eta"])),
                "extinction": ("color3", rgb(p["k"])),
                "roughness": ("vector2", [alpha] * 2),
            },
        )
        scaled = _node(
            "multiply", "scaled", {"in1": ("BSDF", "conductor"), "in2": ("color3", rgb(p["specular_reflectance"]))}
        )
        return Exported(
            {"nodes": [cond, scaled], "out": "scaled"},
            conductor_bsdf_eval(p["eta"], p["k"], alpha, p["specular_reflectance"]),
            ("Mitsuba's separable Smith G -> MaterialX's height-correlated G2",),
        )
    raise CannotExpress(f"format mtlx cannot express model {model_name!r}; it can express: {', '.join(MODELS)}")


def to_document(exported: Exported, name: str):
    """The MaterialX document (nodes, `surface` shader, `surfacematerial` named `name`)."""
    import MaterialX as mx

    doc = mx.createDocument()
    nodes = {}
    for spec in exported.spec["nodes"]:
        node = doc.addNode(spec["category"], spec["name"], spec["type"])
        for key, (kind, value) in spec["inputs"].items():
            if kind == "BSDF":
                node.setConnectedNode(key, nodes[value])
            elif kind == "color3":
                node.setInputValue(key, mx.Color3(*value))
            elif kind == "vector2":
                node.setInputValue(key, mx.Vector2(*value))
            else:
                node.setInputValue(key, float(value))
        nodes[spec["name"]] = node
    surface = doc.addNode("surface", "surface", "surfaceshader")
    surface.setConnectedNode("bsdf", nodes[exported.spec["out"]])
    doc.addMaterialNode(doc.createValidChildName(name), surface)
    return doc


def write(path, exported: Exported, name: str) -> None:
    import MaterialX as mx

    mx.writeToXmlFile(to_document(exported, name), str(path))
