"""The report's resumable phases (brdffit.report.cache, docs/cli.md "brdffit report"): standard-set scores and
sphere renders are written as they are made and read back, bit for bit, by a build with the same inputs and
code; anything else that they depend on gives a new key; an interrupted build keeps what it had finished."""

from __future__ import annotations

import os

import numpy as np
import pytest

from brdffit.data import synthetic
from brdffit.report import cache as rc
from brdffit.report import figures as rf
from brdffit.report import scoring
from brdffit.report.cache import RenderCache, ScoreCache

GGX = {"kd": [0.2, 0.1, 0.05], "ks": [0.5, 0.5, 0.5], "alpha": 0.3, "f0": 0.04}


@pytest.fixture(scope="module")
def chalk():
    return next(m for m in synthetic.load("all") if m.name == "chalk")


def test_scores_are_read_back_and_keyed_on_their_inputs(chalk, tmp_path):
    cache = ScoreCache(tmp_path)
    made = scoring._Scores(chalk, scoring._scorer(), cache)("ggx", GGX)
    assert cache.new == 1 and len((tmp_path / "scores.jsonl").read_text().splitlines()) == 1

    def no_scoring(*_):
        raise AssertionError("scored again")

    again = scoring._Scores(chalk, no_scoring, ScoreCache(tmp_path))
    assert again("ggx", GGX) == made  # exactly the floats that were written
    # a param one ulp away, another model or another material is a new item
    nudged = {**GGX, "alpha": float(np.nextafter(0.3, 1.0))}
    for model, params, mat in (("ggx", nudged, chalk), ("beckmann", GGX, chalk)):
        with pytest.raises(AssertionError, match="scored again"):
            scoring._Scores(mat, no_scoring, ScoreCache(tmp_path))(model, params)
    gold = next(m for m in synthetic.load("all") if m.name == "gold")
    with pytest.raises(AssertionError, match="scored again"):
        scoring._Scores(gold, no_scoring, ScoreCache(tmp_path))("ggx", GGX)


def test_a_line_cut_off_by_an_interruption_is_ignored(tmp_path):
    cache = ScoreCache(tmp_path)
    cache.put("a", [1.0, 2.0])
    with open(tmp_path / "scores.jsonl", "a", encoding="utf-8") as fh:
        fh.write('{"key": "b", "values": [3.0,')  # the process stopped mid-line
    again = ScoreCache(tmp_path)
    assert again.get("a") == [1.0, 2.0] and again.get("b") is None
    again.put("b", [3.0])  # written on a line of its own after the broken one
    assert ScoreCache(tmp_path).get("b") == [3.0] and ScoreCache(tmp_path).get("a") == [1.0, 2.0]


def test_data_identity_follows_the_file(tmp_path):
    class Mat:
        name, source = "m", str(tmp_path / "m.h5")

    path = tmp_path / "m.h5"
    path.write_bytes(b"one")
    first = rc.data_identity(Mat)
    os.utime(path, ns=(1, 1))
    assert rc.data_identity(Mat) != first  # a touched (or replaced) data file is new data
    assert rc.item_key(a=1.0, b=[1, 2]) == rc.item_key(b=[1, 2], a=1.0) != rc.item_key(a=1.0, b=[1, 3])
    assert len(rc.code_digest(rc.RENDERED)) == 64 and rc.code_digest(rc.RENDERED) != rc.code_digest(rc.NUMERICS)


def test_sphere_renders_resume_after_an_interruption(chalk, tmp_path, monkeypatch):
    from brdffit.render import compare

    recs = [{"model": "ggx", "params": GGX, "error": 0.1}]
    real, calls = compare.render_sphere, []

    def stops_after_one(*args, **kw):
        if calls:
            raise KeyboardInterrupt
        calls.append(args)
        return real(*args, **kw)

    monkeypatch.setattr(compare, "render_sphere", stops_after_one)
    with pytest.raises(KeyboardInterrupt):  # the data was rendered, then the run stopped at the fit
        rf.material_spheres(chalk, recs, tmp_path / "a.png", 16, 2, "sun", RenderCache(tmp_path / "c"))
    assert len(list((tmp_path / "c" / "renders").iterdir())) == 1  # one whole image, no partial file
    monkeypatch.setattr(compare, "render_sphere", lambda *a, **k: calls.append(a) or real(*a, **k))
    calls.clear()
    cache = RenderCache(tmp_path / "c")
    _, de = rf.material_spheres(chalk, recs, tmp_path / "b.png", 16, 2, "sun", cache)
    assert (cache.hits, cache.new, len(calls)) == (1, 1, 1)  # only the missing render was made
    _, de_fresh = rf.material_spheres(chalk, recs, tmp_path / "d.png", 16, 2, "sun")  # no cache
    assert de == de_fresh and (tmp_path / "b.png").read_bytes() == (tmp_path / "d.png").read_bytes()
