"""load_materials: files, directories, lists, synthetic delegation, and clear errors for unusable specs."""

import shutil
import types

import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.data import sources
from brdffit.data.material import Material
from brdffit.data.merl import MerlTable, write_merl
from brdffit.data.sources import ACCEPTED, load_materials
from brdffit.errors import DataError
from brdffit.measure import measurement_set
from brdffit.merl_grid import DIMS


@pytest.fixture(scope="module")
def merl_dir(tmp_path_factory):
    """Two small-valued MERL files (a constant and a θh ramp) and an unrelated file."""
    d = tmp_path_factory.mktemp("merl")
    write_merl(d / "b-const.binary", MerlTable.from_values(np.full((3, *DIMS), 0.25)))
    ramp = np.broadcast_to(np.arange(90.0)[None, :, None, None] / 90, (3, *DIMS))
    write_merl(d / "a-ramp.binary", MerlTable.from_values(ramp))
    (d / "notes.txt").write_text("not data\n")
    return d


def test_file_directory_and_lists(merl_dir, nbrdf_dir, tmp_path):
    (one,) = load_materials(str(merl_dir / "b-const.binary"))
    assert (one.name, one.kind, one.source) == ("b-const", "merl", str(merl_dir / "b-const.binary"))
    both = load_materials(merl_dir)  # a directory: its .binary/.h5 files, sorted; other files ignored
    assert [m.name for m in both] == ["a-ramp", "b-const"]
    nb = load_materials(nbrdf_dir)
    assert len(nb) == 100 and all(m.kind == "nbrdf" for m in nb) and nb[0].name == "alum-bronze"
    mixed = load_materials([merl_dir / "b-const.binary", str(nbrdf_dir / "chrome.h5"), merl_dir])
    assert [m.name for m in mixed] == ["b-const", "chrome", "a-ramp"]  # b-const given twice: kept once

    # a mixed directory
    shutil.copy(nbrdf_dir / "chrome.h5", tmp_path / "chrome.h5")
    shutil.copy(merl_dir / "a-ramp.binary", tmp_path / "a-ramp.binary")
    assert [(m.name, m.kind) for m in load_materials(tmp_path)] == [("a-ramp", "merl"), ("chrome", "nbrdf")]


def test_samples_and_evaluate(merl_dir, nbrdf_dir):
    m = measurement_set(4)
    const, ramp = load_materials([merl_dir / "b-const.binary", merl_dir / "a-ramp.binary"])
    f = np.asarray(const.sample(m))
    assert f.shape == (m.size, 3)
    np.testing.assert_allclose(f, 0.25, rtol=1e-15)
    # MERL samples are exact bin lookups by index; evaluate() at the same directions lands in the same bins
    assert np.array_equal(np.asarray(ramp.sample(m)), np.asarray(ramp.evaluate(m.wi, m.wo)))
    i = np.asarray(m.index) // (90 * 180)
    np.testing.assert_allclose(np.asarray(ramp.sample(m))[:, 0], i / 90, rtol=1e-15)
    (chrome,) = load_materials(nbrdf_dir / "chrome.h5")
    g = np.asarray(chrome.sample(m))
    assert g.shape == (m.size, 3) and np.all(np.isfinite(g)) and np.all(g >= 0)


def test_material_with_a_sampler():
    mat = Material(
        "s",
        "synthetic:s",
        "synthetic",
        lambda wi, wo: jnp.ones(wi.shape),
        sampler=lambda ms: ms.cos_i[:, None] * jnp.ones(3),
    )
    m = measurement_set(8)
    assert np.array_equal(np.asarray(mat.sample(m))[:, 1], np.asarray(m.cos_i))
    plain = Material("p", "synthetic:p", "synthetic", lambda wi, wo: wi + wo)
    assert np.array_equal(np.asarray(plain.sample(m)), np.asarray(m.wi + m.wo))


def test_synthetic_specs_are_delegated(monkeypatch):
    calls = []

    def load(name):
        calls.append(name)
        return [Material(f"syn-{name}", f"synthetic:{name}", "synthetic", lambda wi, wo: jnp.zeros(wi.shape))]

    monkeypatch.setattr(sources, "synthetic", types.SimpleNamespace(load=load))
    out = load_materials(["synthetic:all", "synthetic:two-lobe"])
    assert calls == ["all", "two-lobe"] and [m.name for m in out] == ["syn-all", "syn-two-lobe"]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nowhere/at/all.binary", "nowhere/at/all.binary: no such file or directory"),
        ("synthetic:", "empty synthetic name"),
        ("NOTES", "unsupported file type '.txt'"),
        ("EMPTY", "directory holds no .binary or .h5 files"),
    ],
)
def test_unknown_specs_error_clearly(spec, message, merl_dir, tmp_path):
    spec = {"NOTES": str(merl_dir / "notes.txt"), "EMPTY": str(tmp_path)}.get(spec, spec)
    with pytest.raises(DataError) as err:
        load_materials(spec)
    assert message in str(err.value) and spec in str(err.value)
    if "synthetic" not in spec:
        assert ACCEPTED in str(err.value)


def test_bad_files_inside_a_directory_name_the_file(tmp_path):
    write_merl(tmp_path / "good.binary", MerlTable.from_values(np.zeros((3, *DIMS))))
    (tmp_path / "bad.binary").write_bytes(b"")
    with pytest.raises(DataError, match=r"bad\.binary: empty file"):
        load_materials(tmp_path)
    with pytest.raises(DataError, match="no materials given"):
        load_materials([])


def test_the_shared_data_folder_follows_brdffit_shared_data(monkeypatch, tmp_path):
    """`BRDFFIT_SHARED_DATA` names the shared data folder for the package (`shared_data_dir`, which the
    benchmarks use) and for the tests (tests/shared_data.py, behind the `nbrdf_dir` and `published_dir`
    fixtures); without it, ../shared/data beside the repository."""
    import shared_data

    from brdffit.data import _DEFAULT_SHARED_DATA, shared_data_dir, shared_data_path

    monkeypatch.delenv("BRDFFIT_SHARED_DATA", raising=False)
    assert shared_data_path() == _DEFAULT_SHARED_DATA
    monkeypatch.setenv("BRDFFIT_SHARED_DATA", str(tmp_path / "absent"))
    assert shared_data_path() == tmp_path / "absent" and shared_data_dir() is None
    monkeypatch.setenv("BRDFFIT_SHARED_DATA", str(tmp_path))
    assert shared_data_dir() == tmp_path
    # the tests read the folder the variable named when the run started (or the default)
    assert shared_data.SHARED_DATA == shared_data.NBRDF_DIR.parent == shared_data.PUBLISHED_DIR.parent
    with pytest.raises(pytest.skip.Exception, match="absent.*BRDFFIT_SHARED_DATA"):
        shared_data.need_shared(tmp_path / "absent")
