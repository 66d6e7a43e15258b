"""Published fits (.fit, Ngan et al. 2005 / Löw et al. 2012 / Bagher et al. 2012): parsing and the mapping."""

import pytest

from brdffit.data.published import (
    NGAN_CLASSES,
    load_published,
    parse_fit_file,
    parse_fit_text,
    to_registry,
)
from brdffit.errors import DataError

REGISTRY_NAMES = {"ward", "ward-duer", "blinn-phong", "lafortune", "cook-torrance", "ashikhmin-shirley", "he"}
# docs/models.md: our parameter names of each fitted model (besides kd, ks)
SHAPE_PARAMS = {
    "ward": {"alpha"},
    "ward-duer": {"alpha"},
    "blinn-phong": {"n"},
    "lafortune": {"cxy", "cz", "n"},
    "cook-torrance": {"m", "f0"},
    "ashikhmin-shirley": {"n", "rs"},
    "he": {"sigma", "tau", "eta"},
}


def test_mapping_table():
    assert {name for name, _ in NGAN_CLASSES.values()} == REGISTRY_NAMES
    assert len(NGAN_CLASSES) == 7
    for cls, (name, fields) in NGAN_CLASSES.items():
        assert cls.startswith("Ngan")
        assert fields["albedo"] == "ks"
        assert set(fields.values()) == {"ks"} | SHAPE_PARAMS[name], cls
    assert NGAN_CLASSES["NganWard"][1]["roughness"] == "alpha"
    assert NGAN_CLASSES["NganWardDuer"][1]["roughness"] == "alpha"
    assert NGAN_CLASSES["NganCookTorrance"][1] == {"albedo": "ks", "roughness": "m", "eta": "f0"}
    assert NGAN_CLASSES["NganHe"][1] == {
        "albedo": "ks",
        "roughness": "sigma",
        "autocorrelation": "tau",
        "eta": "eta",
    }
    assert NGAN_CLASSES["NganAshikhminShirley"][1]["fresnelReflectance"] == "rs"
    assert NGAN_CLASSES["NganLafortune"][1]["Cxy"] == "cxy" and NGAN_CLASSES["NganLafortune"][1]["Cz"] == "cz"
    assert NGAN_CLASSES["NganBlinnPhong"][1]["sharpness"] == "n"


def _entries(path):
    return [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def test_every_shared_file_parses(published_dir):
    files = sorted(published_dir.glob("*.fit"))
    assert len(files) == 14
    for path in files:
        fits = parse_fit_file(path)
        assert len(fits) == len(_entries(path)) > 0, path.name
        assert len({f.material for f in fits}) == len(fits)
        for f in fits:
            assert f.path == str(path) and f.line >= 1 and f.fields
            assert isinstance(f.diffuse, list) and len(f.diffuse) == 3


def test_every_ngan_line_maps(published_dir):
    files = sorted(published_dir.glob("ngan_*.fit"))
    assert len(files) == 7
    mapped = set()
    for path in files:
        fits = parse_fit_file(path)
        assert len(fits) == 86, path.name
        names = set()
        for fit in fits:
            name, params = to_registry(fit)
            assert name in REGISTRY_NAMES
            assert set(params) == {"kd", "ks"} | SHAPE_PARAMS[name]
            assert all(isinstance(x, float) for x in params["kd"] + params["ks"])
            assert all(isinstance(params[p], float) for p in SHAPE_PARAMS[name])
            names.add(name)
            mapped.add((fit.material, name))
        assert len(names) == 1, path.name  # one model per file
    assert len(mapped) == 7 * 86


def test_values_of_known_lines(published_dir):
    fits = {f.material: f for f in parse_fit_file(published_dir / "ngan_he.fit")}
    fit = fits["blue-acrylic"]
    assert fit.model == "NganHe" and fit.line == 3
    assert to_registry(fit) == (
        "he",
        {"kd": [0.0147, 0.0334, 0.0641], "ks": [2.93, 1.92, 1.17], "tau": 28.7, "sigma": 0.063, "eta": 1.08},
    )
    lf = {f.material: f for f in parse_fit_file(published_dir / "ngan_lafortune.fit")}["blue-acrylic"]
    assert to_registry(lf)[1] == {
        "kd": [0.0145, 0.0332, 0.064],
        "ks": [0.0238, 0.0164, 0.01],
        "cxy": -0.577,
        "cz": 0.577,
        "n": 4060.0,
    }


def test_load_published_reports_unmapped(published_dir):
    pub = load_published(published_dir)
    assert len(pub) == 7 * 86 + 2 * 100  # Ngan's and Löw's E1 fits (both made with the Ngan metric)
    assert pub[("gold-metallic-paint", "ward")]["alpha"] > 0
    assert len(pub.by_metric["low-e2"]) == 4 * 100  # Löw's E2 fits
    assert len(pub.by_metric[None]) == 100  # Bagher's fits (model `sgd`): the metric is not stated
    assert all(k[1] == "sgd" for k in pub.by_metric[None])
    assert not pub.unmapped  # every class of the shared files has a model now
    bagher = parse_fit_file(published_dir / "bagher_sgd.fit")[0]
    assert len(bagher.fields["eta"]) == 2 and len(bagher.fields["eta"][0]) == 3  # nested lists parse
    assert isinstance(bagher.fields["c"][0], float)


def test_grammar_details():
    text = (
        "# comment\n"
        "\n"
        "  a-b2 = Aggregate( Lambertian(albedo=[1, 2.5e-3, -.5]) ,"
        " NganWard(albedo = 0.1, roughness = 2E1) )  # x\n"
        "bare = NganBlinnPhong(albedo = [1, 1, 1], sharpness = 3)\n"
    )
    a, bare = parse_fit_text(text, "t.fit")
    assert (a.material, a.model, a.line) == ("a-b2", "NganWard", 3)
    assert a.diffuse == [1.0, 2.5e-3, -0.5] and a.fields == {"albedo": 0.1, "roughness": 20.0}
    assert to_registry(a) == ("ward", {"kd": [1.0, 2.5e-3, -0.5], "ks": 0.1, "alpha": 20.0})
    assert bare.diffuse is None and to_registry(bare)[1]["kd"] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("line", "message"),
    [
        (
            "x = Aggregate(Lambertian(albedo = [1, 2, 3]), NganWard(albedo = [1, 2, 3], roughness = ))",
            "bad.fit:2:88: expected a number",
        ),
        (
            "x = Aggregate(Lambertian(albedo = [1, 2, 3]) NganWard(roughness = 1))",
            "expected ')', found 'NganWard'",
        ),
        ("x = NganWard(albedo = 1, roughness = 2", "expected ')', found end of line"),
        ("x NganWard(albedo = 1)", "bad.fit:2: expected 'material-name = Aggregate(...)'"),
        ("x = NganWard(albedo = 1, albedo = 2)", "field 'albedo' given twice"),
        ("x = NganWard(albedo = 1) trailing", "expected end of line, found 'trailing'"),
        ("x = NganWard(albedo = __import__('os'))", "bad.fit:2:34: unexpected character"),
        ("x = NganWard(albedo = 1; roughness = 2)", "unexpected character ';'"),
        ("x = Aggregate(Foo(a = 1), NganWard(albedo = 1))", "unexpected Aggregate contents"),
        ("x = Aggregate(Lambertian(color = 1), NganWard(albedo = 1))", "expected Lambertian(albedo = value)"),
        ("x = [1, 2]", "expected a model name"),
        ("first = NganWard(albedo = 1, roughness = 2)", "material 'first' already given at line 1"),
    ],
)
def test_malformed_lines_name_file_and_line(line, message):
    text = "first = NganWard(albedo = 1, roughness = 2)\n" + line + "\n"
    with pytest.raises(DataError) as err:
        parse_fit_text(text, "bad.fit")
    assert message in str(err.value)
    assert str(err.value).startswith("bad.fit:2")


def test_mapping_errors_name_the_line():
    (fit,) = parse_fit_text("\nm = NganWard(albedo = 1, sharpness = 2)\n", "f.fit")
    with pytest.raises(DataError, match=r"f\.fit:2: NganWard lacks roughness; has unexpected sharpness"):
        to_registry(fit)
    (fit,) = parse_fit_text("m = NganWard(albedo = [1, 2], roughness = 1)\n", "f.fit")
    with pytest.raises(DataError, match=r"f\.fit:1: NganWard albedo is \[1\.0, 2\.0\]; expected a number or"):
        to_registry(fit)
    (fit,) = parse_fit_text("m = NganWard(albedo = 1, roughness = [1, 2, 3])\n", "f.fit")
    with pytest.raises(DataError, match=r"roughness is \[1\.0, 2\.0, 3\.0\]; expected a number"):
        to_registry(fit)
    (fit,) = parse_fit_text("m = Bagher(c = 1)\n", "f.fit")
    with pytest.raises(DataError, match=r"f\.fit:1: Bagher lacks .*; expected fields albedo"):
        to_registry(fit)
    (fit,) = parse_fit_text("m = SomeOtherModel(c = 1)\n", "f.fit")
    assert to_registry(fit) is None  # a class without a model: reported as unmapped by load_published


def test_bad_directories(tmp_path):
    with pytest.raises(DataError, match="not a directory"):
        load_published(tmp_path / "nope")
    with pytest.raises(DataError, match=r"no \.fit files"):
        load_published(tmp_path)
    (tmp_path / "a.fit").write_text("m = NganWard(albedo = 1, roughness = 2)\n")
    (tmp_path / "b.fit").write_text("m = NganWard(albedo = 1, roughness = 3)\n")
    with pytest.raises(DataError, match=r"b\.fit:1: m / ward already given at .*a\.fit:1"):
        load_published(tmp_path)


def test_mapped_params_fit_the_registered_models(published_dir):
    # models are registered by other modules; check the ones that exist, skip the rest
    import brdffit.models as models

    pub = load_published(published_dir)
    checked = set()
    for (_, name), params in pub.items():
        if name not in models.REGISTRY:
            continue
        model = models.get_model(name)
        assert set(params) <= set(model.param_names), name
        p = model.params_from(params)
        assert p["kd"].shape == (3,) and p["ks"].shape == (3,)
        checked.add(name)
    if not checked:
        pytest.skip("none of the seven Ngan models is registered yet")
