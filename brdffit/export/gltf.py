"""glTF 2.0: a minimal valid `.gltf` (one UV-sphere mesh, its material, embedded buffer) per fit
(docs/export.md, "glTF 2.0").

The material is core metallic-roughness plus KHR_materials_specular; `evaluate` is the glTF 2.0 Appendix B
BRDF with that extension (`brdffit.models.renderer.gltf_pbr_eval`). Forms:
- `gltf-pbr` → its own params: exact.
- `lambert` → baseColor = kd, metallic 0, specularFactor 0 (no specular lobe, and the diffuse weight
  1 − max F is 1): exact where kd ≤ 1 (glTF clamps colours into [0, 1]).
- `ggx` → dielectric: baseColor = kd, roughness = √α, specularFactor = max_c ks (our F90 = ks per channel, glTF's
  dielectric F90 = specularFactor), specularColorFactor = ks·f0 / (0.04 · specularFactor) (so F0 = ks·f0);
  approximate: glTF weights the diffuse by 1 − max F, uses the separable Smith G and a grey F90.
- `ggx-aniso` → the `ggx` form with KHR_materials_anisotropy: glTF makes the roughness along the anisotropy
  direction α_t = mix(α, 1, strength²) ≥ the other one α_b = roughness², so the rougher of our (αx, αy) is α_t:
  for αx ≥ αy, roughness = √αy, anisotropyStrength = √((αx − αy)/(1 − αy)), anisotropyRotation = 0 (along the
  mesh tangent, our x); else the same with x and y swapped and anisotropyRotation = π/2. The mesh carries
  TANGENT vectors along its latitude lines (the frame of `brdffit render`'s sphere, `render.vec.tangent_frame`).
  The extension's G is the height-correlated Smith G2 (ours), but it clamps V = G2/(4 cos θi cos θo) to ≤ 1,
  which cuts grazing pairs (cos θi cos θo < G2/4); elsewhere a lobe with no diffuse and a grey ks is exact.
  Approximate as `ggx` in the diffuse weight and F90, and roughnesses above 1 (glTF's limit) are clipped.
- `mitsuba-roughconductor` → a dielectric with a black base: specularFactor = max_c R (R the
  specular_reflectance), specularColorFactor = R·F_conductor(0°; η, k) / (0.04 · specularFactor), roughness = √α,
  so that F0 = R·F_conductor(0°) and F90 = max_c R. (glTF's metal has F90 = 1, which a fitted R < 1 — most
  measured metals — cannot have: the NBRDF brass fit deviates by 8.3 that way, 0.56 this way.) Approximate:
  Schlick vs. the conductor Fresnel, grey F90.
"""

from __future__ import annotations

import base64
import json

import numpy as np

from brdffit.export.base import CannotExpress, Exported, rgb
from brdffit.models import get_model
from brdffit.models.renderer import GLTF_DIELECTRIC_F0, gltf_anisotropic_eval, gltf_pbr_eval
from brdffit.terms import fresnel as fr

EXTENSION = "gltf"
MODELS = ("gltf-pbr", "lambert", "ggx", "ggx-aniso", "mitsuba-roughconductor")
SPECULAR_EXT = "KHR_materials_specular"
ANISOTROPY_EXT = "KHR_materials_anisotropy"


def _gltf(base_color, metallic, roughness, specular, specular_color, notes=(), anisotropy=None) -> Exported:
    """The glTF material; `anisotropy` = (strength, rotation) adds KHR_materials_anisotropy."""
    p = {
        "base_color": np.clip(np.asarray(rgb(base_color)), 0.0, 1.0),
        "metallic": float(np.clip(metallic, 0.0, 1.0)),
        "roughness": float(np.clip(roughness, 0.0, 1.0)),
        "specular": float(np.clip(specular, 0.0, 1.0)),
        "specular_color": np.maximum(np.asarray(rgb(specular_color)), 0.0),
    }
    model = get_model("gltf-pbr")
    params = model.params_from(p)
    if anisotropy is None:
        return Exported(p, lambda wi, wo: gltf_pbr_eval(params, wi, wo), tuple(notes))
    strength, rotation = float(np.clip(anisotropy[0], 0.0, 1.0)), float(anisotropy[1])
    p["anisotropy"] = {"strength": strength, "rotation": rotation}
    return Exported(p, gltf_anisotropic_eval(params, strength, rotation), tuple(notes))


def anisotropy_of(alpha_x: float, alpha_y: float) -> tuple[float, float, float]:
    """(roughness, anisotropyStrength, anisotropyRotation) whose glTF roughnesses (α_t along the rotated tangent,
    α_b across) are (αx, αy), each clipped to glTF's [0, 1] (module docstring)."""
    ax, ay = (float(np.clip(a, 0.0, 1.0)) for a in (alpha_x, alpha_y))
    hi, lo, rotation = (ax, ay, 0.0) if ax >= ay else (ay, ax, np.pi / 2)
    strength = np.sqrt((hi - lo) / (1.0 - lo)) if lo < 1.0 else 0.0
    return float(np.sqrt(lo)), float(strength), float(rotation)


def express(model_name: str, params: dict) -> Exported:
    p = {k: np.asarray(v, np.float64) for k, v in params.items()}
    if model_name == "gltf-pbr":
        return _gltf(p["base_color"], p["metallic"], p["roughness"], p["specular"], p["specular_color"])
    if model_name == "lambert":
        return _gltf(p["kd"], 0.0, 1.0, 0.0, 1.0)
    if model_name in ("ggx", "ggx-aniso"):
        ks = np.broadcast_to(p["ks"], (3,))
        s = float(min(np.max(ks), 1.0))
        sc = ks * float(p["f0"]) / (GLTF_DIELECTRIC_F0 * s) if s > 0 else np.ones(3)
        if model_name == "ggx":
            return _gltf(p["kd"], 0.0, np.sqrt(min(float(p["alpha"]), 1.0)), s, sc,
                         ("diffuse weighted by 1 - max F", "separable Smith G", "grey dielectric F90 = max(ks)"))
        ax, ay = float(np.mean(p["alpha_x"])), float(np.mean(p["alpha_y"]))
        roughness, strength, rotation = anisotropy_of(ax, ay)
        notes = ("diffuse weighted by 1 - max F", "grey dielectric F90 = max(ks)",
                 "the extension clamps V = G2/(4 cos(theta_i) cos(theta_o)) to at most 1 (grazing pairs)")
        if max(ax, ay) > 1.0:
            notes += ("alpha above 1 clipped to glTF's roughness range",)
        return _gltf(p["kd"], 0.0, roughness, s, sc, notes, anisotropy=(strength, rotation))
    if model_name == "mitsuba-roughconductor":
        r = np.broadcast_to(p["specular_reflectance"], (3,))
        f0 = np.asarray(fr.conductor(1.0, p["eta"], p["k"])) * r
        s = float(min(np.max(r), 1.0))
        sc = f0 / (GLTF_DIELECTRIC_F0 * s) if s > 0 else np.ones(3)
        return _gltf(
            np.zeros(3),
            0.0,
            np.sqrt(min(float(p["alpha"]), 1.0)),
            s,
            sc,
            ("Schlick F0 = R F_conductor(0°), grey F90 = max(R) (a black-based dielectric)",),
        )
    raise CannotExpress(f"format gltf cannot express model {model_name!r}; it can express: {', '.join(MODELS)}")


def uv_sphere(n_lat: int = 32, n_lon: int = 64):
    """Unit sphere about the +y axis: positions = normals (V, 3) float32, triangle indices (F·3,) uint16,
    counter-clockwise seen from outside (glTF's front faces), and glTF TANGENTs (V, 4) float32: the unit
    ∂p/∂φ along the latitude lines, (cos φ, 0, −sin φ) — normalize(y × n), the tangent of `brdffit render`'s
    sphere (`render.vec.tangent_frame`) — with w = +1 (bitangent n × t), defined at the poles too."""
    th = np.linspace(0.0, np.pi, n_lat + 1)
    ph = np.linspace(0.0, 2 * np.pi, n_lon + 1)
    t, q = np.meshgrid(th, ph, indexing="ij")
    pos = np.stack([np.sin(t) * np.sin(q), np.cos(t), np.sin(t) * np.cos(q)], -1).reshape(-1, 3)
    tan = np.stack([np.cos(q), np.zeros_like(q), -np.sin(q), np.ones_like(q)], -1).reshape(-1, 4)
    idx = []
    w = n_lon + 1
    for i in range(n_lat):
        for j in range(n_lon):
            a, b = i * w + j, (i + 1) * w + j
            if i > 0:
                idx.append((a, b, a + 1))
            if i < n_lat - 1:
                idx.append((a + 1, b, b + 1))
    return pos.astype(np.float32), np.asarray(idx, np.uint16).reshape(-1), tan.astype(np.float32)


def to_gltf(exported: Exported, name: str) -> dict:
    """The glTF 2.0 JSON document (dict); an anisotropic material's mesh carries its TANGENTs."""
    p = exported.spec
    aniso = p.get("anisotropy")
    pos, idx, tan = uv_sphere()
    blob_pos = pos.tobytes()
    blob_idx = idx.tobytes()
    pad = (-len(blob_pos)) % 4
    n = len(blob_pos)
    # buffer: positions | normals (= positions on the unit sphere) | [tangents] | padding | indices
    blob_tan = tan.tobytes() if aniso else b""
    data = blob_pos + blob_pos + blob_tan + b"\0" * pad + blob_idx
    uri = "data:application/octet-stream;base64," + base64.b64encode(data).decode("ascii")
    idx_offset = 2 * n + len(blob_tan) + pad
    material = {
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": [float(c) for c in p["base_color"]] + [1.0],
            "metallicFactor": p["metallic"],
            "roughnessFactor": p["roughness"],
        },
        "extensions": {
            SPECULAR_EXT: {
                "specularFactor": p["specular"],
                "specularColorFactor": [float(c) for c in p["specular_color"]],
            }
        },
    }
    attributes = {"POSITION": 0, "NORMAL": 1}
    accessors = [
        {
            "bufferView": 0,
            "componentType": 5126,
            "count": len(pos),
            "type": "VEC3",
            "min": [float(v) for v in pos.min(0)],
            "max": [float(v) for v in pos.max(0)],
        },
        {"bufferView": 1, "componentType": 5126, "count": len(pos), "type": "VEC3"},
        {"bufferView": 2, "componentType": 5123, "count": len(idx), "type": "SCALAR"},
    ]
    views = [
        {"buffer": 0, "byteOffset": 0, "byteLength": n, "target": 34962},
        {"buffer": 0, "byteOffset": n, "byteLength": n, "target": 34962},
        {"buffer": 0, "byteOffset": idx_offset, "byteLength": len(blob_idx), "target": 34963},
    ]
    used = [SPECULAR_EXT]
    if aniso:
        material["extensions"][ANISOTROPY_EXT] = {"anisotropyStrength": aniso["strength"],
                                                 "anisotropyRotation": aniso["rotation"]}
        used.append(ANISOTROPY_EXT)
        attributes["TANGENT"] = 3
        accessors.append({"bufferView": 3, "componentType": 5126, "count": len(tan), "type": "VEC4"})
        views.append({"buffer": 0, "byteOffset": 2 * n, "byteLength": len(blob_tan), "target": 34962})
    return {
        "asset": {"version": "2.0", "generator": "brdffit export (docs/export.md)"},
        "extensionsUsed": used,
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [
            {
                "name": "sphere",
                "primitives": [{"attributes": attributes, "indices": 2, "material": 0, "mode": 4}],
            }
        ],
        "materials": [material],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(data), "uri": uri}],
    }


def write(path, exported: Exported, name: str) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(to_gltf(exported, name), fh, indent=1)
        fh.write("\n")
