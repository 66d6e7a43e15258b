"""`brdffit render` (sphere grid with ΔE2000 maps, glass/metal scene) and the image helpers."""

import argparse
import json

import numpy as np
import pytest

from brdffit.cli import render as command
from brdffit.errors import BrdffitError
from brdffit.render import compare, image


def _args(*argv):
    p = argparse.ArgumentParser()
    command.add_arguments(p)
    return p.parse_args(argv)


def test_delta_e_2000_basics():
    a = np.full((2, 2, 3), 0.5)
    assert np.allclose(image.delta_e_2000(a, a), 0.0)
    de = image.delta_e_2000(np.zeros((1, 1, 3)), np.ones((1, 1, 3)))
    assert 99.0 < float(de[0, 0]) < 101.0  # black vs white: ΔL* = 100
    assert image.srgb_encode(np.array([0.0, 1.0]))[1] == pytest.approx(1.0)


def test_identical_model_has_zero_delta_e():
    hdr = np.random.default_rng(0).random((16, 16, 3)).astype(np.float32)
    row = compare.build_row("x", hdr, [("same", hdr.copy()), ("darker", 0.5 * hdr)])
    assert row.mean_delta_e[0] == 0.0
    assert row.mean_delta_e[1] > 1.0


def test_grid_from_results(tmp_path, capsys):
    res = tmp_path / "results.jsonl"
    line = {
        "material": "gold",
        "model": "lambert",
        "params": {"kd": [0.7, 0.7, 0.7]},
        "error": 0.01,
        "seconds": 0.1,
        "iterations": 3,
        "converged": True,
        "source": "synthetic",
    }
    res.write_text(json.dumps(line) + "\n")
    out = tmp_path / "grid.png"
    hdr = tmp_path / "grid.npy"
    rc = command.run(
        _args(
            "synthetic:gold",
            "--model",
            "lambert",
            "--results",
            str(res),
            "--lighting",
            "point",
            "--size",
            "24",
            "--spp",
            "1",
            "--hdr",
            str(hdr),
            "--out",
            str(out),
        )
    )
    assert rc == 0 and out.stat().st_size > 1000
    mosaic = np.load(hdr)
    assert mosaic.shape == (24, 48, 3) and np.isfinite(mosaic).all() and mosaic.max() > 0
    assert "mean ΔE2000" in capsys.readouterr().out
    with pytest.raises(BrdffitError, match="no line for material"):
        command.run(
            _args("synthetic:gold", "--model", "ggx", "--results", str(res), "--size", "8", "--out", str(out))
        )


def test_render_errors_are_one_line(tmp_path):
    out = str(tmp_path / "x.png")
    with pytest.raises(BrdffitError, match="needs DATA"):
        command.run(_args("--model", "ggx", "--out", out))
    with pytest.raises(BrdffitError, match="at least one --model"):
        command.run(_args("synthetic:chalk", "--out", out))
    with pytest.raises(BrdffitError, match="unknown model"):
        command.run(_args("synthetic:chalk", "--model", "nope", "--out", out))
    with pytest.raises(BrdffitError, match="--spp must be"):
        command.run(_args("--scene", "glass-metal", "--spp", "0", "--out", out))


def test_glass_metal_scene(tmp_path):
    out = tmp_path / "scene.png"
    hdr = tmp_path / "scene.npy"
    rc = command.run(
        _args(
            "--scene",
            "glass-metal",
            "--lighting",
            "point",
            "--size",
            "48",
            "--spp",
            "1",
            "--depth",
            "3",
            "--hdr",
            str(hdr),
            "--out",
            str(out),
        )
    )
    assert rc == 0 and out.exists()
    img = np.load(hdr)
    assert img.shape == (32, 48, 3) and np.isfinite(img).all()
    lum = img.mean(-1)
    assert (lum < 0.1 * np.median(lum)).mean() > 0.01  # shadows of the spheres on the ground
