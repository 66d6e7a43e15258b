"""Figures (brdffit.plots) and `brdffit plot` (brdffit.cli.plot): the plotted numbers are the model's.

Every test reads the data back from the artists (Line2D.get_xydata, AxesImage.get_array) and compares it with
an independent evaluation, then checks the PNG's pixel size (dpi ≥ 120).
"""

import argparse
import json

import jax.numpy as jnp
import matplotlib.image as mpimg
import numpy as np
import pytest

from brdffit import plots, spectral
from brdffit.cli import plot as plot_command
from brdffit.data.material import Material
from brdffit.errors import BrdffitError
from brdffit.geometry import half_diff_to_io, half_vector
from brdffit.models import REGISTRY, Param, linear_model
from brdffit.terms import fresnel, ndf, shadowing

pytestmark = pytest.mark.filterwarnings("ignore:Aligning")


def _blinn(p, wi, wo):
    h = half_vector(wi, wo)
    v = (p["n"] + 2.0) / (2.0 * jnp.pi) * jnp.maximum(h[..., 2], 0.0) ** p["n"]
    return jnp.broadcast_to(v[..., None], wi.shape[:-1] + (3,))


TOY = linear_model("toy-blinn", (Param("n", 1.0, 1e4, 50.0),), _blinn, "test-only Blinn-Phong")
TRUE = {"kd": [0.05, 0.03, 0.02], "ks": [0.4, 0.3, 0.2], "n": 80.0}
FIT_A = {"kd": [0.04, 0.03, 0.02], "ks": [0.3, 0.3, 0.3], "n": 40.0}


def _toy_material():
    p = TOY.params_from(TRUE)
    return Material(name="toy", source="test", kind="synthetic", evaluate=lambda wi, wo: TOY.eval(p, wi, wo))


def _by_gid(fig, gid):
    for ax in fig.axes:
        for art in list(ax.lines) + list(ax.images) + list(ax.patches) + list(ax.texts):
            if art.get_gid() == gid:
                return art
    raise AssertionError(f"no artist {gid!r}")


def _saved(fig, tmp_path, name):
    path = tmp_path / name
    plots.save(fig, path)
    img = mpimg.imread(path)
    w_in, h_in = fig.get_size_inches()
    assert fig.dpi >= 120
    assert img.shape[1] == pytest.approx(w_in * fig.dpi, abs=2) and img.shape[0] == pytest.approx(h_in * fig.dpi, abs=2)
    return img


def _all_labelled(fig):
    for ax in fig.axes:
        if ax.name == "polar" or not ax.axison or ax.get_label() == "<colorbar>":
            continue
        assert ax.get_xlabel() and (ax.get_ylabel() or ax.images), ax.get_title()


# --------------------------------------------------------------------------------------------- fresnel


def test_plot_fresnel_data_is_the_spectral_fresnel(tmp_path):
    mats = ["copper", "aluminium", "iron", "diamond", "glass", "water"]
    fig = plots.plot_fresnel(mats)
    for name in mats:
        xy = _by_gid(fig, f"exact:{name}").get_xydata()
        c = np.cos(np.radians(xy[:, 0]))
        assert xy[0, 0] == 0 and xy[-1, 0] == 90
        np.testing.assert_allclose(xy[:, 1], spectral.fresnel_rgb(name, c) @ plots.LUMINANCE, atol=1e-12)
        sch = _by_gid(fig, f"schlick:{name}").get_xydata()
        f0 = spectral.f0_rgb(name)
        expect = np.asarray(fresnel.schlick(f0, np.cos(np.radians(sch[:, 0]))[:, None])) @ plots.LUMINANCE
        np.testing.assert_allclose(sch[:, 1], expect, atol=1e-12)
        assert _by_gid(fig, f"schlick:{name}").get_linestyle() == "--"
        # swatch colour and printed numbers
        np.testing.assert_allclose(_by_gid(fig, f"swatch:{name}").get_facecolor()[:3], spectral.display_srgb(f0))
        text = _by_gid(fig, f"label:{name}").get_text()
        assert " ".join(f"{v:.3f}" for v in f0) in text and spectral.MATERIALS[name].source in text
    # Hoffman's values beside ours for the published metals, including silver and iron
    for name in ("silver", "iron", "gold"):
        text = _by_gid(fig, f"label:{name}").get_text()
        assert " ".join(f"{v:.3f}" for v in spectral.PUBLISHED_F0[name]) in text
    strip = np.asarray(_by_gid(fig, "strip").get_array())
    assert strip.shape == (len(mats), 91, 3)
    np.testing.assert_allclose(strip[0, 45], spectral.display_srgb(spectral.fresnel_rgb("copper", np.cos(np.pi / 4))))
    assert fig.axes[0].get_legend() is not None
    _all_labelled(fig)
    _saved(fig, tmp_path, "fresnel.png")


# --------------------------------------------------------------------------------------------- ndf


def test_plot_ndf_curves_are_the_ndf_module(tmp_path):
    fig = plots.plot_ndf([0.3, 0.6], gtr_gamma=(1.0, 3.0))
    for a in (0.3, 0.6):
        for key, d_fn, lam_fn in (
            ("beckmann", lambda c, a=a: ndf.d_beckmann(c, a), lambda c, a=a: ndf.lambda_beckmann(c, a)),
            ("ggx", lambda c, a=a: ndf.d_ggx(c, a), lambda c, a=a: ndf.lambda_ggx(c, a)),
            ("gtr1", lambda c, a=a: ndf.d_gtr(c, a, 1.0), lambda c, a=a: ndf.lambda_gtr(c, a, 1.0)),
            (
                "phong",
                lambda c, a=a: ndf.d_phong(c, 2 / a**2 - 2),
                lambda c, a=a: ndf.lambda_phong(c, 2 / a**2 - 2),
            ),
        ):
            xy = _by_gid(fig, f"D:{key}:{a:g}").get_xydata()
            c = np.cos(np.radians(xy[:, 0]))
            np.testing.assert_allclose(xy[:, 1], np.asarray(d_fn(c)), rtol=1e-12)
            g1 = _by_gid(fig, f"G1:{key}:{a:g}").get_xydata()
            np.testing.assert_allclose(g1[:, 1], 1.0 / (1.0 + np.asarray(lam_fn(c))), rtol=1e-10)
            pol = _by_gid(fig, f"polar:{key}:{a:g}").get_xydata()
            half = pol[len(c) :]
            np.testing.assert_allclose(half[:, 1], np.asarray(d_fn(c)) / float(d_fn(1.0)), rtol=1e-12)
    # G2 at the first roughness: height-correlated ≥ separable = G1²
    lam = np.asarray(ndf.lambda_ggx(np.cos(np.radians(_by_gid(fig, "G2hc:ggx").get_xydata()[:, 0])), 0.3))
    np.testing.assert_allclose(_by_gid(fig, "G2hc:ggx").get_ydata(), 1 / (1 + 2 * lam), rtol=1e-12)
    np.testing.assert_allclose(_by_gid(fig, "G2sep:ggx").get_ydata(), np.asarray(shadowing.g2_separable(lam, lam)))
    assert np.all(_by_gid(fig, "G2hc:ggx").get_ydata() >= _by_gid(fig, "G2sep:ggx").get_ydata() - 1e-15)
    assert fig.axes[0].get_yscale() == "log"
    _all_labelled(fig)
    _saved(fig, tmp_path, "ndf.png")


def test_matched_roughness():
    assert float(plots.phong_exponent(0.5)) == pytest.approx(6.0)
    assert float(ndf.phong_alpha(plots.phong_exponent(0.3))) == pytest.approx(0.3)
    with pytest.raises(BrdffitError):
        plots.plot_ndf([0.0])


# --------------------------------------------------------------------------------------------- lobe


@pytest.mark.parametrize("log,cosine", [(False, False), (True, True)])
def test_plot_lobe_data_and_models(tmp_path, log, cosine):
    mat = _toy_material()
    rec = {"material": "toy", "model": TOY, "params": FIT_A, "error": 0.01}
    fig = plots.plot_lobe(mat, [(TOY, TRUE), rec], theta_i=(30, 60), log=log, cosine=cosine)
    for ti in (30, 60):
        ax = [a for a in fig.axes if a.get_title() == f"θi = {ti:g}°"][0]
        lines = {ln.get_gid(): ln for ln in ax.lines if ln.get_gid()}
        xy = lines["cart:data: toy"].get_xydata()
        to = np.radians(xy[:, 0])
        t = np.radians(ti)
        wi = jnp.broadcast_to(jnp.array([-np.sin(t), 0.0, np.cos(t)]), (len(to), 3))
        wo = jnp.stack([jnp.sin(to), jnp.zeros_like(to), jnp.cos(to)], axis=-1)
        scale = np.cos(t) if cosine else 1.0
        data = np.asarray(mat.evaluate(wi, wo)) @ plots.LUMINANCE * scale
        np.testing.assert_allclose(xy[:, 1], data, rtol=1e-12)
        model_a = np.asarray(TOY.eval(TOY.params_from(FIT_A), wi, wo)) @ plots.LUMINANCE * scale
        np.testing.assert_allclose(lines["cart:toy-blinn (Ngan E = 0.01)"].get_ydata(), model_a, rtol=1e-12)
        # the exact model equals the data; the peak is at the mirror direction θo = +θi
        np.testing.assert_allclose(lines["cart:toy-blinn"].get_ydata(), data, rtol=1e-12)
        assert abs(xy[np.argmax(xy[:, 1]), 0] - ti) < 1.0
        assert ax.get_yscale() == ("log" if log else "linear")
        assert "(1/sr)" in ax.get_ylabel() and ("cos θi" in ax.get_ylabel()) == cosine
        assert ax.get_legend() is not None
    polar = [a for a in fig.axes if a.name == "polar"][0]
    r = _by_gid(fig, "polar:data: toy").get_ydata()
    cart = [a for a in fig.axes if a.get_title() == "θi = 30°"][0].lines[0].get_ydata()
    if not log:
        np.testing.assert_allclose(r, cart)
    else:
        floor = np.nanmax([ln.get_ydata().max() for ln in fig.axes[1].lines if ln.get_gid()]) * 1e-4
        np.testing.assert_allclose(r, np.log10(np.maximum(cart, floor) / floor), rtol=1e-10)
    assert polar.get_title()
    _all_labelled(fig)
    _saved(fig, tmp_path, "lobe.png")


def test_plot_lobe_rejects_bad_angles():
    with pytest.raises(BrdffitError, match="theta-i"):
        plots.plot_lobe(_toy_material(), [(TOY, TRUE)], theta_i=(95,))


# --------------------------------------------------------------------------------------------- slice


def test_plot_slice_images(tmp_path):
    mat = _toy_material()
    fig = plots.plot_slice(mat, (TOY, FIT_A), n=45)
    data = np.ma.filled(_by_gid(fig, "data").get_array(), np.nan)
    model = np.ma.filled(_by_gid(fig, "model").get_array(), np.nan)
    diff = np.ma.filled(_by_gid(fig, "model − data").get_array(), np.nan)
    t = np.radians((np.arange(45) + 0.5) / 45 * 90.0)
    th, td = np.meshgrid(t, t, indexing="ij")
    wi, wo = half_diff_to_io(jnp.asarray(th), 0.0, jnp.asarray(td), np.pi / 2)
    ok = (np.asarray(wi[..., 2]) > 0) & (np.asarray(wo[..., 2]) > 0)
    exp_d = np.asarray(mat.evaluate(wi, wo)) @ plots.LUMINANCE
    exp_m = np.asarray(TOY.eval(TOY.params_from(FIT_A), wi, wo)) @ plots.LUMINANCE
    np.testing.assert_allclose(data[ok], exp_d[ok], rtol=1e-12)
    np.testing.assert_allclose(model[ok], exp_m[ok], rtol=1e-12)
    np.testing.assert_allclose(diff[ok], exp_m[ok] - exp_d[ok], rtol=1e-9, atol=1e-15)
    assert ok.all() and np.all(np.isfinite(data))  # at φd = 90° both directions stay above the horizon
    for gid in ("data", "model", "model − data"):
        im = _by_gid(fig, gid)
        assert im.colorbar is not None and "(1/sr)" in im.colorbar.ax.get_ylabel()
    assert type(_by_gid(fig, "data").norm).__name__ == "LogNorm"
    assert type(_by_gid(fig, "model − data").norm).__name__ == "SymLogNorm"
    _all_labelled(fig)
    _saved(fig, tmp_path, "slice.png")


def test_fit_inputs():
    with pytest.raises(BrdffitError, match="model"):
        plots.plot_slice(_toy_material(), {"params": {}})
    with pytest.raises(BrdffitError, match="unknown model"):
        plots.plot_slice(_toy_material(), ("no-such-model", {}))


# --------------------------------------------------------------------------------------------- command


def _parse(argv):
    parser = argparse.ArgumentParser(prog="brdffit plot")
    plot_command.add_arguments(parser)
    return parser.parse_args(argv)


def test_command_fresnel_and_ndf(tmp_path, capsys):
    out = tmp_path / "f.png"
    assert plot_command.run(_parse(["fresnel", "--materials", "copper,gold", "water", "--out", str(out)])) == 0
    printed = capsys.readouterr().out
    assert "main/Cu/Johnson" in printed and "0.955 0.638 0.538" in printed and out.stat().st_size > 10_000
    assert mpimg.imread(out).shape[1] >= 1200
    out = tmp_path / "sub" / "n.png"
    assert plot_command.run(_parse(["ndf", "--roughness", "0.25", "--out", str(out)])) == 0
    assert out.exists()
    with pytest.raises(BrdffitError, match="unknown material"):
        plot_command.run(_parse(["fresnel", "--materials", "kryptonite", "--out", str(out)]))
    with pytest.raises(BrdffitError, match="not a number"):
        plot_command.run(_parse(["ndf", "--roughness", "rough", "--out", str(out)]))
    with pytest.raises(BrdffitError, match="PNG"):
        plot_command.run(_parse(["ndf", "--out", str(tmp_path / "x.pdf")]))


@pytest.fixture
def toy_merl(tmp_path, monkeypatch):
    from brdffit.data.merl import model_to_merl, write_merl

    monkeypatch.setitem(REGISTRY, TOY.name, TOY)
    path = tmp_path / "toy.binary"
    write_merl(path, model_to_merl(TOY, TOY.params_from(TRUE), name="toy"))
    return path


def test_command_lobe_and_slice_from_results(tmp_path, toy_merl):
    res = tmp_path / "results.jsonl"
    rec = {"material": "toy", "model": TOY.name, "params": FIT_A, "error": 0.02, "seconds": 1.0,
           "iterations": 3, "converged": True, "source": str(toy_merl)}  # fmt: skip
    res.write_text(json.dumps(rec) + "\n")
    out = tmp_path / "lobe.png"
    args = ["lobe", str(toy_merl), "--results", str(res), "--theta-i", "20,45", "--log", "--out", str(out)]
    assert plot_command.run(_parse(args)) == 0 and out.exists()
    out = tmp_path / "slice.png"
    args = ["slice", str(toy_merl), "--model", TOY.name, "--results", str(res), "--out", str(out)]
    assert plot_command.run(_parse(args)) == 0 and out.exists()
    out2 = tmp_path / "planes.png"
    args = ["lobe", str(toy_merl), "--results", str(res), "--plane", "0,90", "--out", str(out2)]
    assert plot_command.run(_parse(args)) == 0 and out2.exists()
    out3 = tmp_path / "phi.png"
    args = ["slice", str(toy_merl), "--model", TOY.name, "--results", str(res), "--phi-h", "--theta-d", "20",
            "--out", str(out3)]
    assert plot_command.run(_parse(args)) == 0 and out3.exists()
    with pytest.raises(BrdffitError, match="--theta-d"):
        plot_command.run(_parse(args[:-3] + ["95", "--out", str(out3)]))
    with pytest.raises(BrdffitError, match="no such results file"):
        plot_command.run(_parse(["slice", str(toy_merl), "--model", TOY.name, "--results", "nope.jsonl",
                                 "--out", str(out)]))  # fmt: skip
    with pytest.raises(BrdffitError, match="unknown model"):
        plot_command.run(_parse(["slice", str(toy_merl), "--model", "nonesuch", "--out", str(out)]))
    with pytest.raises(BrdffitError, match="no --model"):
        plot_command.run(_parse(["lobe", str(toy_merl), "--out", str(out)]))


def test_command_fits_what_results_lack(tmp_path, toy_merl, capsys, monkeypatch):
    """A model missing from --results goes to brdffit.fit.fit_material (stubbed here: a real fit compiles for
    about a minute; the fitter has its own tests) and its result is used and printed."""
    from brdffit import fit

    calls = []

    def fake_fit(material, model_name, config=None):
        calls.append((material.name, model_name))
        return fit.FitResult(material=material.name, model=model_name, params=TRUE, error=1e-9, seconds=0.1,
                             iterations=5, converged=True, source=material.source)  # fmt: skip

    monkeypatch.setattr(fit, "fit_material", fake_fit)
    out = tmp_path / "lobe.png"
    assert plot_command.run(_parse(["lobe", str(toy_merl), "--model", TOY.name, "--out", str(out)])) == 0
    log = capsys.readouterr().err
    assert "fitting toy-blinn to toy" in log
    rec = json.loads(log.strip().splitlines()[-1])
    assert calls == [("toy", TOY.name)] and rec["model"] == TOY.name and rec["params"] == TRUE


def test_figures_leave_the_backend_and_rcparams_alone(tmp_path):
    """Importing brdffit.plots and brdffit.report and drawing a figure choose no matplotlib backend, import no
    pyplot and leave rcParams as they were (a notebook's inline backend keeps working). Run in a fresh
    interpreter with a non-default backend selected first."""
    import subprocess
    import sys
    from pathlib import Path

    code = """
import json, sys
import matplotlib
matplotlib.use("svg")
keys = ["font.size", "axes.titlesize", "axes.labelsize", "legend.fontsize"]
before = {k: matplotlib.rcParams[k] for k in keys}
import brdffit.plots, brdffit.report, brdffit.report.figures
from brdffit import plots
plots.save(plots.plot_ndf([0.3], gtr_gamma=()), sys.argv[1])
print(json.dumps({"backend": matplotlib.get_backend(), "pyplot": "matplotlib.pyplot" in sys.modules,
                  "rc_same": before == {k: matplotlib.rcParams[k] for k in keys}}))
"""
    png = tmp_path / "ndf.png"
    root = Path(__file__).resolve().parents[1]
    res = subprocess.run([sys.executable, "-c", code, str(png)], cwd=root, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out == {"backend": "svg", "pyplot": False, "rc_same": True}
    assert mpimg.imread(png).shape[2] in (3, 4)


def test_plot_phi_slice_is_flat_for_isotropic_data_and_not_for_a_brushed_target(tmp_path):
    """θh × φh slice: the images are the material (in its tangent frame) and the model at the grid's
    directions; an isotropic material's rows (φh) are identical, a brushed one's are not, and its highlight is
    wider across the tangent (φh = 90°) than along it."""
    from brdffit.data.sources import load_materials

    mat = _toy_material()
    fig = plots.plot_phi_slice(mat, (TOY, FIT_A), n=36)
    data = np.ma.filled(_by_gid(fig, "data").get_array(), np.nan)
    model = np.ma.filled(_by_gid(fig, "model").get_array(), np.nan)
    th, ph, wi, wo, ok = plots.phi_slice_directions(36)
    assert ok.all()  # θd = 10°: every direction is above the horizon
    np.testing.assert_allclose(data, np.asarray(mat.evaluate(jnp.asarray(wi), jnp.asarray(wo))) @ plots.LUMINANCE,
                               rtol=1e-12)
    np.testing.assert_allclose(model, np.asarray(TOY.eval(TOY.params_from(FIT_A), jnp.asarray(wi),
                                                          jnp.asarray(wo))) @ plots.LUMINANCE, rtol=1e-12)
    np.testing.assert_allclose(data, np.broadcast_to(data[:1], data.shape), rtol=1e-9)  # isotropic: flat in φh
    _all_labelled(fig)
    _saved(fig, tmp_path, "phi_slice.png")

    brushed = load_materials("synthetic:brushed-steel-rotated")[0]
    img, _, _ = plots.phi_slice_images(brushed, (TOY, FIT_A), n=36)
    # in the tangent frame (the target's brushing at 30° to the data's x): the highlight's half-width along θh
    # is smallest at φh = 0 (along the tangent) and largest at 90°
    width = [(img[i] > 0.5 * img[i].max()).sum() for i in range(36)]
    assert width[0] < width[18] and width[35] < width[18]
    assert np.ptp(img[:, 10]) > 0.5 * img[:, 10].max()


def test_plot_lobe_in_two_planes(tmp_path):
    """`planes`: one column per (plane azimuth, θi); the plane φ = 90° is the xz plane rotated about the normal."""
    from brdffit.data.sources import load_materials

    mat = load_materials("synthetic:brushed-aluminium")[0]
    fig = plots.plot_lobe(mat, [(TOY, TRUE)], theta_i=(30, 60), planes=(0, 90), log=True)
    assert len([a for a in fig.axes if a.name == "polar"]) == 4
    for ph in (0, 90):
        ax = [a for a in fig.axes if a.get_title() == f"θi = 30°, plane φ = {ph}°"][0]
        xy = {ln.get_gid(): ln for ln in ax.lines if ln.get_gid()}["cart:data: brushed-aluminium"].get_xydata()
        wi, wo = plots.incidence_plane(30.0, xy[:, 0], ph)
        c, s = np.cos(np.radians(ph)), np.sin(np.radians(ph))
        np.testing.assert_allclose(wo[:, :2], np.sin(np.radians(xy[:, 0]))[:, None] * [c, s], atol=1e-15)
        np.testing.assert_allclose(xy[:, 1], np.asarray(mat.evaluate(jnp.asarray(wi), jnp.asarray(wo)))
                                   @ plots.LUMINANCE, rtol=1e-12)
        lo, hi = ax.get_ylim()
        assert hi <= 3.0 * np.nanmax(xy[:, 1]) * 1.0001  # the log axis is not stretched by curves at 0
    # the brushed highlight (αx 0.05 along x, αy 0.3 across): narrow in the plane along the tangent
    peaks = {}
    for ph in (0, 90):
        ax = [a for a in fig.axes if a.get_title() == f"θi = 30°, plane φ = {ph}°"][0]
        y = [ln for ln in ax.lines if ln.get_gid() == "cart:data: brushed-aluminium"][0].get_ydata()
        peaks[ph] = (y > 0.5 * y.max()).sum()
    assert peaks[0] * 3 < peaks[90]
    _all_labelled(fig)
    _saved(fig, tmp_path, "lobe2.png")
