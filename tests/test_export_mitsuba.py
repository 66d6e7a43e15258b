"""Exported Mitsuba 3 XML against Mitsuba itself (`scalar_rgb`): every file loads with `mitsuba.load_file`, its
eval matches our model at ≥ 500 random direction pairs (≤ 1e-3 where export.json says exact, and equal to the
reported max_rel_dev ±10% where not, checked at the standard set's worst direction; the anisotropic GGX and
Beckmann fits through Mitsuba's alpha_u/alpha_v, on the 4-D standard set), and a round-trip render:
Mitsuba's render of the exported sphere against `brdffit render`'s of the same fit in the same scene."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

mi = pytest.importorskip("mitsuba", reason="mitsuba 3 is not importable: Mitsuba export checks skipped")
try:
    mi.set_variant("scalar_rgb")
except Exception as exc:  # pragma: no cover - depends on the mitsuba build
    pytest.skip(f"mitsuba has no scalar_rgb variant ({exc})", allow_module_level=True)

from helpers import lobe_pairs, mitsuba_f  # noqa: E402

import brdffit  # noqa: E402,F401
from brdffit.export import export_results  # noqa: E402
from brdffit.export.base import max_rel_dev, rel_dev  # noqa: E402
from brdffit.export.mitsuba import express  # noqa: E402
from brdffit.measure import measurement_set  # noqa: E402
from brdffit.measure_aniso import anisotropic_set  # noqa: E402
from brdffit.models import get_model  # noqa: E402

ROUGH = {"specular_reflectance": [0.9, 0.75, 0.5], "alpha": 0.12, "eta": [0.2, 0.92, 1.1], "k": [3.9, 2.45, 2.14]}
RECORDS = [
    {"material": "red", "model": "lambert", "params": {"kd": [0.6, 0.2, 0.1]}},
    {"material": "copper", "model": "mitsuba-roughconductor", "params": ROUGH},
    {
        "material": "gold",
        "model": "microfacet:ggx:smith-separable:conductor",
        "params": {"alpha": 0.3, "eta": [0.143, 0.374, 1.442], "k": [3.983, 2.385, 1.603], "ks": [1.0, 0.9, 0.8]},
    },
    {
        "material": "plastic",
        "model": "ggx",
        "params": {"kd": [0.3, 0.1, 0.05], "ks": [0.5, 0.5, 0.5], "alpha": 0.1, "f0": 0.05},
    },
    {
        "material": "paint",
        "model": "beckmann",
        "params": {"kd": [0.1, 0.3, 0.2], "ks": [0.3, 0.3, 0.3], "alpha": 0.25, "f0": 0.3},
    },
    {
        "material": "brushed",
        "model": "ggx-aniso",
        "params": {"kd": [0.02, 0.02, 0.02], "ks": [0.8, 0.8, 0.8], "alpha_x": 0.06, "alpha_y": 0.3, "f0": 0.6},
    },
    {
        "material": "satin",
        "model": "beckmann-aniso",
        "params": {"kd": [0.2, 0.05, 0.1], "ks": [0.3, 0.2, 0.2], "alpha_x": 0.35, "alpha_y": 0.1, "f0": 0.1},
    },
]
N_PAIRS = 600


COS_CUT = float(np.cos(np.radians(80.0)))  # the standard measurement set's θ < 80° (max_rel_dev's domain)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("mitsuba") / "export"
    entries = export_results(RECORDS, "mitsuba", out)  # max_rel_dev on the standard measurement set
    assert json.loads((out / "export.json").read_text()) == entries
    return out, entries


def test_exactness_is_as_documented(exported):
    _, entries = exported
    assert [e["exact"] for e in entries] == [True, True, True, False, False, False, False]
    assert entries[2]["file"] == "gold_microfacet-ggx-smith-separable-conductor.xml"
    assert all(e["max_rel_dev"] > 1e-2 for e in entries[3:])  # the approximations are visible


@pytest.mark.parametrize("i", range(len(RECORDS)))
def test_mitsuba_eval_matches_reported_deviation(exported, i):
    out, entries = exported
    rec, entry = RECORDS[i], entries[i]
    bsdf = mi.load_file(str(out / entry["file"]))
    model = get_model(rec["model"])
    p = model.params_from(rec["params"])
    alpha = float(np.mean(rec["params"].get("alpha", rec["params"].get("alpha_x", 0.2))))
    wi, wo = lobe_pairs(N_PAIRS, 40 + i, alpha, cos_min=COS_CUT)
    ours = np.asarray(model.eval(p, jnp.asarray(wi), jnp.asarray(wo)))
    dev = np.asarray(rel_dev(jnp.asarray(mitsuba_f(bsdf, wi, wo)), jnp.asarray(ours)))
    if entry["exact"]:
        assert dev.max() <= 1e-3, dev.max()
        assert dev.max() < 1e-4  # float32 rounding only
    else:
        reported = entry["max_rel_dev"]
        assert dev.max() <= 1.1 * reported
        # at the standard set's worst direction Mitsuba shows the reported deviation (the 4-D one: anisotropic)
        mset = anisotropic_set("standard") if model.anisotropic else measurement_set()
        ex = express(rec["model"], rec["params"])
        d, j = max_rel_dev(ex.evaluate, model, rec["params"], mset, with_argmax=True)
        assert d == pytest.approx(reported, rel=1e-12)
        wj, oj = np.asarray(mset.wi[j : j + 1]), np.asarray(mset.wo[j : j + 1])
        at_worst = float(
            rel_dev(jnp.asarray(mitsuba_f(bsdf, wj, oj)), model.eval(p, jnp.asarray(wj), jnp.asarray(oj)))[0]
        )
        assert at_worst == pytest.approx(reported, rel=0.1)


# ------------------------------------------------------------------------------------------ round-trip render

SIZE, SPP = 64, 1024  # converged: the difference halves from 256 to 1024 spp (0.95% -> 0.46% for copper)
LIGHT_POS, LIGHT_I = (-3.0, 4.0, 5.0), 150.0  # brdffit's "point" lighting preset (brdffit.render.scene)


def mitsuba_sphere(bsdf, size, spp, pole_up: bool = False):
    """The sphere-grid scene of `brdffit render --lighting point` in Mitsuba: unit sphere at the origin, the
    preset's point light, black surroundings, the 30° camera at (0, 0, 4.5), box filter, direct lighting.
    `pole_up`: the sphere turned so that its pole (Mitsuba's local z) is the world's +y, so that its ∂p/∂u (the
    first shading tangent, alpha_u's axis) runs along the latitude lines about +y like brdffit's tangent frame
    (`render.vec.tangent_frame`); Mitsuba's default sphere has its pole towards this camera."""
    sphere = {"type": "sphere", "center": [0, 0, 0], "radius": 1.0, "bsdf": bsdf}
    if pole_up:  # local z -> world +y
        sphere = {"type": "sphere", "bsdf": bsdf,
                  "to_world": mi.ScalarTransform4f().rotate(axis=[1, 0, 0], angle=-90.0)}
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "direct"},
            "sensor": {
                "type": "perspective",
                "fov": 30.0,
                "fov_axis": "y",
                "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4.5], target=[0, 0, 0], up=[0, 1, 0]),
                "sampler": {"type": "independent", "sample_count": spp},
                "film": {
                    "type": "hdrfilm",
                    "width": size,
                    "height": size,
                    "rfilter": {"type": "box"},
                    "pixel_format": "rgb",
                },
            },
            "sphere": sphere,
            "light": {
                "type": "point",
                "position": list(LIGHT_POS),
                "intensity": {"type": "rgb", "value": [LIGHT_I] * 3},
            },
        }
    )
    return np.array(mi.render(scene, spp=spp), np.float64)[..., :3]


@pytest.mark.parametrize("i", [1, 0])
def test_round_trip_render(exported, i):
    """Mitsuba's render of the exported file vs `brdffit render`'s of the fit (same scene): mean relative
    difference on the sphere, Σ|a − b| / Σ b over the pixels covered by the sphere, ≤ 1%."""
    from brdffit.render import compare
    from brdffit.render.scene import from_result

    out, entries = exported
    assert entries[i]["exact"]
    ours = np.asarray(compare.render_sphere(from_result(RECORDS[i]), "point", SIZE, SPP), np.float64)
    theirs = mitsuba_sphere(mi.load_file(str(out / entries[i]["file"])), SIZE, SPP)
    # the sphere: pixels whose centre sees it, and the silhouette pixels it partly covers (black surroundings)
    mask = compare.sphere_mask(SIZE) | (theirs.max(-1) > 0) | (ours.max(-1) > 0)
    assert theirs[mask].mean() > 0.01
    rel = np.abs(ours - theirs)[mask].sum() / theirs[mask].sum()
    mirrored = np.abs(ours[:, ::-1] - theirs)[mask].sum() / theirs[mask].sum()
    assert rel <= 0.01 < mirrored, (rel, mirrored)  # and the comparison sees the image's orientation


def test_round_trip_render_of_an_anisotropic_sphere(exported):
    """The brushed ggx-aniso export (alpha_u 0.06 along the tangent, alpha_v 0.3) rendered by Mitsuba on the
    sphere with its pole up, against brdffit's render of the same BSDF (the export's transcription of Mitsuba's
    eval, tested above) shaded in brdffit's tangent frame: ≤ 1% mean relative difference over the sphere, so the
    two renderers' tangent frames agree; with alpha_u and alpha_v swapped (the frame turned by 90°) the
    difference is many times larger, so the comparison sees the tangent's direction. Our own fit's render differs
    from Mitsuba's by the export's stated approximations only (Schlick vs exact Fresnel, correlated vs separable
    G). Measured (64², 1024 spp): 0.42% (Mitsuba's BSDF), 146% swapped, 0.42% our fit; Mitsuba's default sphere
    (pole towards the camera) 111%."""
    from brdffit.render import compare
    from brdffit.render.scene import from_result, from_shader

    out, entries = exported
    i = 5
    rec = RECORDS[i]
    assert rec["model"] == "ggx-aniso" and entries[i]["model"] == "ggx-aniso"
    ax, ay = rec["params"]["alpha_x"], rec["params"]["alpha_y"]

    def render(ex, a, b):
        surf = from_shader(lambda p, wi, wo: ex.evaluate(wi, wo), (), lobe_alpha=a, anisotropic=True, lobe_alpha_y=b)
        return np.asarray(compare.render_sphere(surf, "point", SIZE, SPP), np.float64)

    theirs = mitsuba_sphere(mi.load_file(str(out / entries[i]["file"])), SIZE, SPP, pole_up=True)
    ours = render(express(rec["model"], rec["params"]), ax, ay)
    swapped = render(express(rec["model"], dict(rec["params"], alpha_x=ay, alpha_y=ax)), ay, ax)
    fit = np.asarray(compare.render_sphere(from_result(rec), "point", SIZE, SPP), np.float64)
    mask = compare.sphere_mask(SIZE) | (theirs.max(-1) > 0) | (ours.max(-1) > 0)
    assert theirs[mask].mean() > 0.01

    def rel(a):
        return np.abs(a - theirs)[mask].sum() / theirs[mask].sum()

    assert rel(ours) <= 0.01, rel(ours)
    assert rel(swapped) > 5 * max(rel(ours), 0.01), (rel(ours), rel(swapped))
    assert rel(fit) <= 0.02, rel(fit)


def test_blend_reflectances_stay_in_mitsubas_range(tmp_path):
    """kd + ks ≤ 1 per channel maximum: an exact blend with both reflectances ≤ 1 (Mitsuba refuses more); beyond,
    clipped to 1 with a note, and the file still loads."""
    from brdffit.export.mitsuba import to_xml

    for kd, ks, clipped in (([0.3, 0.1, 0.05], [0.7, 0.7, 0.7], False), ([0.5, 0.4, 0.3], [0.9, 0.9, 0.9], True)):
        ex = express("ggx", {"kd": kd, "ks": ks, "alpha": 0.2, "f0": 0.04})
        assert any("clipped" in n for n in ex.notes) == clipped
        path = tmp_path / "m.xml"
        path.write_text(to_xml(ex, "m"))
        mi.load_file(str(path))
        if not clipped:  # the blend is the sum kd/π + lobe: Mitsuba's value matches ours up to the lobe's terms
            wi = np.array([[0.0, 0.0, 1.0]])
            wo = np.array([[0.6, 0.0, 0.8]])
            np.testing.assert_allclose(mitsuba_f(mi.load_file(str(path)), wi, wo),
                                       np.asarray(ex.evaluate(jnp.asarray(wi), jnp.asarray(wo))), rtol=1e-4)
