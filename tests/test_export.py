"""`brdffit export` / `brdffit convert` and the export formats: export.json, MaterialX validate(), glTF 2.0
structure (pygltflib), MERL read-back, OpenEXR output, and bad input (one line, exit 2, nothing written).
Mitsuba files are checked against Mitsuba itself in test_export_mitsuba.py."""

import base64
import json
import os
import struct

import jax.numpy as jnp
import numpy as np
import pytest

import brdffit  # noqa: F401
from brdffit.cli.main import main
from brdffit.data import merl
from brdffit.export import export_results, file_name
from brdffit.measure import measurement_set
from brdffit.merl_grid import bin_centre_directions
from brdffit.models import get_model

QUICK = measurement_set((2, 3, 6))  # max_rel_dev on a strided set where the standard one is not needed

RECORDS = [
    {"material": "red", "model": "lambert", "params": {"kd": [0.6, 0.2, 0.1]}},
    {
        "material": "gold",
        "model": "mitsuba-roughconductor",
        "params": {
            "specular_reflectance": [0.9, 0.8, 0.7],
            "alpha": 0.15,
            "eta": [0.143, 0.374, 1.442],
            "k": [3.983, 2.385, 1.603],
        },
    },
    {
        "material": "plastic",
        "model": "ggx",
        "params": {"kd": [0.3, 0.1, 0.05], "ks": [0.4, 0.4, 0.4], "alpha": 0.1, "f0": 0.05},
    },
    {
        "material": "car",
        "model": "gltf-pbr",
        "params": {
            "base_color": [0.7, 0.2, 0.1],
            "metallic": 0.3,
            "roughness": 0.4,
            "specular": 0.8,
            "specular_color": [1.2, 1.0, 0.8],
        },
    },
    {
        "material": "shiny",
        "model": "microfacet",
        "params": {"alpha": 0.3, "f0": [0.9, 0.6, 0.3], "ks": [0.8, 0.8, 0.8]},
    },
]


def _write(path, records):
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return path


def test_file_names():
    assert file_name("gold", "microfacet:ggx:smith-separable:conductor", "xml") == (
        "gold_microfacet-ggx-smith-separable-conductor.xml"
    )


# ------------------------------------------------------------------------------------------- MaterialX

MTLX_STANDARD = {
    "oren_nayar_diffuse_bsdf",
    "generalized_schlick_bsdf",
    "dielectric_bsdf",
    "conductor_bsdf",
    "layer",
    "mix",
    "add",
    "multiply",
    "surface",
    "surfacematerial",
}


def test_mtlx_documents_validate(tmp_path):
    mx = pytest.importorskip("MaterialX")
    recs = [r for r in RECORDS if r["model"] != "gltf-pbr"]
    entries = export_results(recs, "mtlx", tmp_path / "out", mset=QUICK)
    listed = json.loads((tmp_path / "out" / "export.json").read_text())
    assert listed == entries and len(entries) == 4
    assert {e["model"]: e["exact"] for e in entries} == {
        "lambert": True,
        "ggx": True,
        "microfacet": True,
        "mitsuba-roughconductor": False,
    }
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    for e in entries:
        doc = mx.createDocument()
        mx.readFromXmlFile(doc, str(tmp_path / "out" / e["file"]))
        assert tuple(int(x) for x in doc.getVersionString().split(".")) >= (1, 38)
        doc.importLibrary(lib)
        ok, msg = doc.validate()
        assert ok, msg
        nodes = doc.getNodes()
        assert {n.getCategory() for n in nodes} <= MTLX_STANDARD
        assert all(n.getNodeDef() is not None for n in nodes), [n.getName() for n in nodes if not n.getNodeDef()]
        assert len(doc.getMaterialNodes()) == 1


def test_mtlx_ggx_is_generalized_schlick_with_f90_ks(tmp_path):
    """Our ks·Schlick(f0) is generalized Schlick with color0 = ks·f0 and color90 = ks (docs/export.md)."""
    mx = pytest.importorskip("MaterialX")
    export_results([RECORDS[2]], "mtlx", tmp_path, mset=QUICK)
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(tmp_path / "plastic_ggx.mtlx"))
    spec = doc.getNode("specular")
    np.testing.assert_allclose(list(spec.getInputValue("color0")), [0.02] * 3, rtol=1e-6)
    np.testing.assert_allclose(list(spec.getInputValue("color90")), [0.4] * 3, rtol=1e-6)
    np.testing.assert_allclose(list(spec.getInputValue("roughness")), [0.1, 0.1], rtol=1e-6)


# ------------------------------------------------------------------------------------------- glTF


def _gltf_buffer(g):
    uri = g["buffers"][0]["uri"]
    head, data = uri.split(",", 1)
    assert head == "data:application/octet-stream;base64"
    return base64.b64decode(data)


def test_gltf_files_load_and_conform(tmp_path):
    pygltflib = pytest.importorskip("pygltflib")
    recs = [r for r in RECORDS if r["model"] in ("lambert", "ggx", "gltf-pbr", "mitsuba-roughconductor")]
    entries = export_results(recs, "gltf", tmp_path, mset=QUICK)
    assert {e["model"]: e["exact"] for e in entries} == {
        "lambert": True,
        "ggx": False,
        "gltf-pbr": True,
        "mitsuba-roughconductor": False,
    }
    for e in entries:
        path = tmp_path / e["file"]
        gl = pygltflib.GLTF2().load(str(path))
        assert gl.asset.version == "2.0"
        assert len(gl.meshes) == 1 and len(gl.materials) == 1
        g = json.loads(path.read_text())
        # the schema's required fields
        assert "asset" in g and g["asset"]["version"] == "2.0"
        for a in g["accessors"]:
            assert {"componentType", "count", "type"} <= set(a)
        for bv in g["bufferViews"]:
            assert {"buffer", "byteLength"} <= set(bv)
        for prim in g["meshes"][0]["primitives"]:
            assert "attributes" in prim
        assert set(g.get("extensionsUsed", [])) >= set(g["materials"][0].get("extensions", {}))
        blob = _gltf_buffer(g)
        assert len(blob) == g["buffers"][0]["byteLength"]
        for bv in g["bufferViews"]:
            assert bv["byteOffset"] % 4 == 0 and bv["byteOffset"] + bv["byteLength"] <= len(blob)
        pos_acc = g["accessors"][0]
        pos = np.frombuffer(blob, np.float32, pos_acc["count"] * 3, g["bufferViews"][0]["byteOffset"]).reshape(-1, 3)
        np.testing.assert_allclose(pos.min(0), pos_acc["min"], rtol=0, atol=0)
        np.testing.assert_allclose(pos.max(0), pos_acc["max"], rtol=0, atol=0)
        np.testing.assert_allclose(np.linalg.norm(pos, axis=-1), 1.0, atol=1e-6)
        idx_acc = g["accessors"][2]
        idx = np.frombuffer(blob, np.uint16, idx_acc["count"], g["bufferViews"][2]["byteOffset"]).reshape(-1, 3)
        assert idx.max() < len(pos)
        a, b, c = pos[idx[:, 0]], pos[idx[:, 1]], pos[idx[:, 2]]
        n = np.cross(b - a, c - a)
        outward = np.sum(n * (a + b + c), -1)
        assert np.all(outward[np.linalg.norm(n, axis=-1) > 1e-9] > 0)  # counter-clockwise from outside
        pbr = g["materials"][0]["pbrMetallicRoughness"]
        assert all(0 <= v <= 1 for v in pbr["baseColorFactor"]) and len(pbr["baseColorFactor"]) == 4
        assert 0 <= pbr["metallicFactor"] <= 1 and 0 <= pbr["roughnessFactor"] <= 1
    car = json.loads((tmp_path / "car_gltf-pbr.gltf").read_text())["materials"][0]
    assert car["pbrMetallicRoughness"]["roughnessFactor"] == 0.4
    assert car["extensions"]["KHR_materials_specular"] == {
        "specularFactor": 0.8,
        "specularColorFactor": [1.2, 1.0, 0.8],
    }


def _khr_anisotropy_numpy(base, specular, specular_color, roughness, strength, rotation, wi, wo):
    """KHR_materials_anisotropy's BRDF (the extension's "Implementation": D_GGX_anisotropic, V_GGX_anisotropic,
    F_Schlick(f0, f90, VdotH)) with KHR_materials_specular's dielectric layering (metallic 0), in NumPy."""
    t = np.array([np.cos(rotation), np.sin(rotation), 0.0])
    b = np.cross([0.0, 0.0, 1.0], t)
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    nl, nv, nh, vh = wi[:, 2], wo[:, 2], h[:, 2], np.sum(wo * h, -1)
    ab = roughness**2
    at = ab * (1 - strength**2) + strength**2
    a2 = at * ab
    fv = np.stack([ab * (h @ t), at * (h @ b), a2 * nh], -1)
    w2 = a2 / np.sum(fv * fv, -1)
    d = a2 * w2 * w2 / np.pi
    ggxv = nl * np.linalg.norm(np.stack([at * (wo @ t), ab * (wo @ b), nv], -1), axis=-1)
    ggxl = nv * np.linalg.norm(np.stack([at * (wi @ t), ab * (wi @ b), nl], -1), axis=-1)
    v = np.clip(0.5 / (ggxv + ggxl), 0.0, 1.0)
    f0 = np.minimum(0.04 * np.asarray(specular_color), 1.0) * specular
    fr = f0 + (specular - f0) * ((1 - vh) ** 5)[:, None]
    return fr * (d * v)[:, None] + (1 - fr.max(-1, keepdims=True)) * np.asarray(base) / np.pi


@pytest.mark.parametrize("ax,ay", [(0.08, 0.35), (0.4, 0.12)])
def test_gltf_anisotropic_export_is_the_extension_and_ours_for_a_grey_lobe(tmp_path, ax, ay):
    """ggx-aniso → KHR_materials_anisotropy: the exported evaluation is the extension's formula (an independent
    NumPy transcription, at random directions); with no diffuse and a grey ks (where glTF's F90 and diffuse weight
    equal ours) it equals our model to 1e-10 wherever the extension's clamp V ≤ 1 does not bite (cos θi, cos θo
    > ½) — the mapping of (αx, αy) to roughness, strength and rotation is right for either axis being the
    rougher — and export.json reports the clamp's deviation at grazing pairs; the file carries TANGENTs along
    the latitude lines."""
    pygltflib = pytest.importorskip("pygltflib")
    from brdffit.export import gltf

    params = {"kd": [0.0, 0.0, 0.0], "ks": [0.8, 0.8, 0.8], "alpha_x": ax, "alpha_y": ay, "f0": 0.6}
    rec = {"material": "brushed", "model": "ggx-aniso", "params": params}
    (e,) = export_results([rec], "gltf", tmp_path)
    assert not e["exact"] and any("clamps V" in n for n in e["notes"])
    ex = gltf.express("ggx-aniso", params)
    spec = ex.spec
    model = get_model("ggx-aniso")
    rng = np.random.default_rng(5)
    th, ph = np.arccos(rng.uniform(0.5, 1.0, (2, 3000))), rng.uniform(0, 2 * np.pi, (2, 3000))
    wi, wo = (np.stack([np.sin(t) * np.cos(q), np.sin(t) * np.sin(q), np.cos(t)], -1)
              for t, q in zip(th, ph, strict=True))
    ours = np.asarray(model.eval(model.params_from(params), jnp.asarray(wi), jnp.asarray(wo)))
    np.testing.assert_allclose(np.asarray(ex.evaluate(jnp.asarray(wi), jnp.asarray(wo))), ours, rtol=1e-10)
    swapped = gltf.express("ggx-aniso", dict(params, alpha_x=ay, alpha_y=ax))  # the other axis: not the same lobe
    assert np.max(np.abs(np.asarray(swapped.evaluate(jnp.asarray(wi), jnp.asarray(wo))) / ours - 1)) > 0.5
    ext = json.loads((tmp_path / e["file"]).read_text())["materials"][0]["extensions"]["KHR_materials_anisotropy"]
    assert ext == {"anisotropyStrength": spec["anisotropy"]["strength"],
                   "anisotropyRotation": spec["anisotropy"]["rotation"]}
    assert ext["anisotropyRotation"] == (0.0 if ax > ay else pytest.approx(np.pi / 2))
    rng = np.random.default_rng(3)
    wi, wo = (v / np.linalg.norm(v, axis=-1, keepdims=True) for v in
              (rng.normal(size=(2000, 3)) * [1, 1, 0.5] + [0, 0, 0.6] for _ in range(2)))
    up = (wi[:, 2] > 0.02) & (wo[:, 2] > 0.02)
    wi, wo = wi[up], wo[up]
    for kd in ([0.0, 0.0, 0.0], [0.3, 0.2, 0.1]):  # and with a diffuse base (then not exact, but the formula)
        p = dict(params, kd=kd, ks=[0.7, 0.5, 0.3])
        x = gltf.express("ggx-aniso", p)
        want = _khr_anisotropy_numpy(x.spec["base_color"], x.spec["specular"], x.spec["specular_color"],
                                     x.spec["roughness"], x.spec["anisotropy"]["strength"],
                                     x.spec["anisotropy"]["rotation"], wi, wo)
        np.testing.assert_allclose(np.asarray(x.evaluate(jnp.asarray(wi), jnp.asarray(wo))), want, rtol=1e-10)
    g = json.loads((tmp_path / e["file"]).read_text())
    gl = pygltflib.GLTF2().load(str(tmp_path / e["file"]))
    assert "KHR_materials_anisotropy" in gl.extensionsUsed
    prim = g["meshes"][0]["primitives"][0]
    acc = g["accessors"][prim["attributes"]["TANGENT"]]
    assert acc["type"] == "VEC4" and acc["componentType"] == 5126
    blob = _gltf_buffer(g)
    for bv in g["bufferViews"]:
        assert bv["byteOffset"] % 4 == 0 and bv["byteOffset"] + bv["byteLength"] <= len(blob)
    view = g["bufferViews"][acc["bufferView"]]
    tan = np.frombuffer(blob, np.float32, acc["count"] * 4, view["byteOffset"]).reshape(-1, 4)
    nacc = g["accessors"][prim["attributes"]["NORMAL"]]
    nrm = np.frombuffer(blob, np.float32, nacc["count"] * 3, g["bufferViews"][nacc["bufferView"]]["byteOffset"])
    nrm = nrm.reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(tan[:, :3], axis=-1), 1.0, atol=1e-6)
    np.testing.assert_allclose(tan[:, 3], 1.0)
    np.testing.assert_allclose(np.sum(tan[:, :3] * nrm, -1), 0.0, atol=1e-6)
    away = np.abs(nrm[:, 1]) < 0.99  # the renderer's frame: normalize(y × n), away from the poles
    lat = np.cross([0.0, 1.0, 0.0], nrm[away])
    np.testing.assert_allclose(tan[away, :3], lat / np.linalg.norm(lat, axis=-1, keepdims=True), atol=1e-5)


# ------------------------------------------------------------------------------------------- MERL


def test_merl_export_reads_back_as_the_model(tmp_path):
    rec = RECORDS[2]
    (e,) = export_results([rec], "merl", tmp_path, mset=QUICK)
    assert e["exact"] and e["max_rel_dev"] < 1e-12
    table = merl.read_merl(tmp_path / e["file"])
    m = get_model(rec["model"])
    wi, wo = bin_centre_directions()
    ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    f = np.asarray(m.eval(m.params_from(rec["params"]), jnp.asarray(wi), jnp.asarray(wo))).T.reshape(merl.SHAPE)
    v = table.values
    good = ok.reshape(merl.SHAPE[1:])
    assert np.all(table.valid == good)
    # float64 rounding: the only differences are XLA's evaluation order (chunked vs. whole-array jit, ~1e-14)
    # and the file's value/scale storage (≤ 1 ulp)
    np.testing.assert_allclose(v[:, good], f[:, good], rtol=1e-13, atol=0)
    assert np.array_equal(table.raw, merl.model_to_merl(m, rec["params"]).raw)  # the file is the tabulation


def test_convert_results_line(tmp_path, capsys):
    res = _write(tmp_path / "r.jsonl", RECORDS)
    out = tmp_path / "shiny.binary"
    assert main(["convert", str(res), str(out), "--material", "shiny", "--model", "microfacet"]) == 0
    ref = merl.model_to_merl(get_model("microfacet"), RECORDS[4]["params"])
    assert np.array_equal(merl.read_merl(out).raw, ref.raw)


def test_convert_nbrdf(tmp_path, nbrdf_dir):
    from brdffit.data.nbrdf import nbrdf_eval, read_nbrdf

    src = sorted(nbrdf_dir.glob("*.h5"))[0]
    out = tmp_path / "n.binary"
    assert main(["convert", str(src), str(out)]) == 0
    table = merl.read_merl(out)
    wi, wo = bin_centre_directions()
    ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    sel = np.flatnonzero(ok)[::997]
    f = np.asarray(nbrdf_eval(read_nbrdf(src), jnp.asarray(wi[sel]), jnp.asarray(wo[sel])))
    np.testing.assert_allclose(table.values.reshape(3, -1).T[sel], f, rtol=1e-12)


# ------------------------------------------------------------------------------------------- bad input


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert err.startswith("brdffit: error:") and "\n" not in err and "Traceback" not in err
    return err


@pytest.mark.parametrize(
    "argv_tail, words",
    [
        (["--format", "mitsuba", "--material", "nope"], "no fit for material"),
        (["--format", "mitsuba", "--model", "he"], "no fit for"),
        (["--format", "blender"], "unknown export format"),
        (["--format", "mitsuba"], "cannot express model 'gltf-pbr'"),  # one of five cannot: nothing written
        (["--format", "mtlx", "--model", "gltf-pbr"], "cannot express"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, argv_tail, words):
    res = _write(tmp_path / "r.jsonl", RECORDS)
    out = tmp_path / "out"
    assert main(["export", str(res), "--out", str(out)] + argv_tail) == 2
    assert words in _one_line_error(capsys)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.jsonl"]  # no temp folder left either
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert main(["export", str(res), "--out", str(out)] + argv_tail) == 2
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_bad_results_and_convert_input(tmp_path, capsys):
    assert main(["export", str(tmp_path / "missing.jsonl"), "--format", "merl", "--out", str(tmp_path / "o")]) == 2
    assert "no such results file" in _one_line_error(capsys)
    res = _write(tmp_path / "r.jsonl", RECORDS)
    assert main(["convert", str(res), str(tmp_path / "x.binary")]) == 2
    assert "needs --material and --model" in _one_line_error(capsys)
    assert main(["convert", str(res), str(tmp_path / "x.binary"), "--material", "red", "--model", "ggx"]) == 2
    assert "no fit" in _one_line_error(capsys)
    assert main(["convert", str(res), str(tmp_path / "x.png"), "--material", "red", "--model", "lambert"]) == 2
    assert ".binary" in _one_line_error(capsys)
    assert not (tmp_path / "x.binary").exists()


def test_export_cli_prints_and_writes(tmp_path, capsys):
    res = _write(tmp_path / "r.jsonl", RECORDS)
    out = tmp_path / "out"
    assert main(["export", str(res), "--format", "gltf", "--material", "car", "--out", str(out)]) == 0
    assert "car_gltf-pbr.gltf: exact" in capsys.readouterr().out
    (entry,) = json.loads((out / "export.json").read_text())
    assert set(entry) == {"file", "material", "model", "format", "exact", "max_rel_dev"}
    assert entry["format"] == "gltf" and entry["exact"] is True and entry["max_rel_dev"] <= 1e-3
    mask = os.umask(0)
    os.umask(mask)
    assert (out.stat().st_mode & 0o777) == 0o777 & ~mask  # an ordinary folder, not mkdtemp's private one
    assert ((out / "export.json").stat().st_mode & 0o777) == 0o666 & ~mask


# ------------------------------------------------------------------------------------------- OpenEXR


def test_exr_round_trip(tmp_path):
    pytest.importorskip("OpenEXR")
    from brdffit.render import image

    rng = np.random.default_rng(0)
    hdr = (rng.lognormal(size=(7, 11, 3)) * 10).astype(np.float32)
    path = image.save_hdr(tmp_path / "a.exr", hdr)
    assert path.read_bytes()[:4] == struct.pack("<I", 20000630)  # the OpenEXR magic number
    back = image.read_exr(path)
    assert back.shape == hdr.shape and np.array_equal(back, hdr)  # float32, lossless ZIP


def test_render_hdr_writes_exr(tmp_path, capsys):
    """`brdffit render --hdr FILE.exr` writes OpenEXR (the smallest scene render: 12×8 px, 1 spp)."""
    pytest.importorskip("OpenEXR")
    from brdffit.render import image

    exr = tmp_path / "scene.exr"
    args = ["render", "--scene", "glass-metal", "--size", "12", "--spp", "1", "--glass-roughness", "0", "--depth", "1",
            "--hdr", str(exr)]
    assert main(args + ["--out", str(tmp_path / "s.png")]) == 0
    hdr = image.read_exr(exr)
    assert hdr.shape == (8, 12, 3) and hdr.dtype == np.float32
    assert np.all(np.isfinite(hdr)) and hdr.mean() > 0


def test_gltf_pbr_fit_from_the_cli_exports_exactly(tmp_path, capsys):
    """The renderer-native glTF model end to end: `brdffit fit --model gltf-pbr` (fitted directly, every param
    iterated: brdffit/fit/direct.py), then `brdffit export --format gltf` is exact."""
    res = tmp_path / "r.jsonl"
    assert main(["fit", "synthetic:gold", "--model", "gltf-pbr", "--quick", "--out", str(res)]) == 0
    (rec,) = [json.loads(line) for line in res.read_text().splitlines()]
    assert rec["model"] == "gltf-pbr" and np.isfinite(rec["error"]) and rec["error"] < 0.2
    capsys.readouterr()
    out = tmp_path / "out"
    assert main(["export", str(res), "--format", "gltf", "--out", str(out)]) == 0
    assert "gold_gltf-pbr.gltf: exact" in capsys.readouterr().out


def test_mtlx_ggx_aniso_is_exact_on_the_4d_set_and_validates(tmp_path):
    """ggx-aniso → generalized_schlick_bsdf with roughness (αx, αy): exact on the 4-D standard set (where the
    second roughness is seen), and a valid document."""
    mx = pytest.importorskip("MaterialX")
    rec = {"material": "brushed", "model": "ggx-aniso",
           "params": {"kd": [0.05, 0.05, 0.05], "ks": [0.8, 0.7, 0.6], "alpha_x": 0.06, "alpha_y": 0.35, "f0": 0.5}}
    (entry,) = export_results([rec], "mtlx", tmp_path / "out")
    assert entry["exact"] and entry["max_rel_dev"] < 1e-12, entry
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(tmp_path / "out" / entry["file"]))
    np.testing.assert_allclose(list(doc.getNode("specular").getInputValue("roughness")), [0.06, 0.35], rtol=1e-6)
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    doc.importLibrary(lib)
    ok, msg = doc.validate()
    assert ok, msg
    # the swapped roughnesses are another BRDF: the check sees the second axis
    from brdffit.export.base import max_rel_dev
    from brdffit.export.mtlx import express
    from brdffit.measure_aniso import anisotropic_set

    swapped = express("ggx-aniso", {**rec["params"], "alpha_x": 0.35, "alpha_y": 0.06})
    assert max_rel_dev(swapped.evaluate, get_model("ggx-aniso"), rec["params"], anisotropic_set("coarse")) > 0.5
