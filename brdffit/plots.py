"""Figures: Fresnel curves of real materials, NDF / shadowing curves, BRDF lobes, θh × θd slices.

Every function returns a `matplotlib.figure.Figure` drawn with the Agg backend (no display needed); save it
with ``fig.savefig(path, dpi=fig.dpi)`` (or `save`). The plotted numbers are exactly the model evaluations,
so tests read them back from the artists (``line.get_xydata()``, ``image.get_array()``).

Scalar curves of RGB quantities show the luminance Y of linear sRGB, Y = 0.2126 R + 0.7152 G + 0.0722 B
(IEC 61966-2-1, the middle row of its RGB → XYZ matrix), unless a channel is asked for.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")

import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import colors as mcolors  # noqa: E402
from matplotlib import patheffects  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from brdffit import spectral  # noqa: E402
from brdffit.errors import BrdffitError  # noqa: E402
from brdffit.terms import fresnel  # noqa: E402

DPI = 130
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # IEC 61966-2-1 sRGB: Y of linear R, G, B
CHANNELS = {
    "Y": LUMINANCE,
    "r": np.array([1.0, 0, 0]),
    "g": np.array([0, 1.0, 0]),
    "b": np.array([0, 0, 1.0]),
}

#: The classic Fresnel figure (Hoffman 2013; Real-Time Rendering 4th ed. Fig. 9.19): three metals, three
#: dielectrics.
FRESNEL_MATERIALS = ("copper", "aluminium", "iron", "diamond", "glass", "water")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">")
_MODEL_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")

plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 9})


def save(fig: Figure, path) -> None:
    """Write a figure as PNG at its own dpi (≥ 120) and close it."""
    fig.savefig(path, dpi=max(fig.dpi, 120))
    plt.close(fig)


def luminance(rgb, channel: str = "Y"):
    """(..., 3) linear RGB -> (...) luminance Y (or one channel: 'r', 'g', 'b')."""
    try:
        w = CHANNELS[channel]
    except KeyError:
        raise BrdffitError(f"unknown channel {channel!r}; use one of {', '.join(CHANNELS)}") from None
    return np.asarray(rgb, dtype=np.float64) @ w


def _line_colour(name: str):
    """A material's own colour for a line on white: the hue and saturation of its linear-sRGB F0 (saturation
    raised 1.6× so copper and gold read as such), with a brightness that keeps the order of the F0 luminance
    but stays visible on white (value 0.2–0.72); dielectrics come out as greys."""
    f0 = np.clip(spectral.f0_rgb(name), 0.0, 1.0)
    h, sat, _ = mcolors.rgb_to_hsv(f0 / max(float(f0.max()), 1e-6))
    y = float(np.clip(f0 @ LUMINANCE, 0.0, 1.0))
    value = 0.2 + 0.52 * y**0.5
    return tuple(mcolors.hsv_to_rgb((h, min(1.0, 1.6 * sat), value)))


# ---------------------------------------------------------------------------------------------------------
# Fresnel


def fresnel_curves(name: str, theta_deg):
    """(exact, schlick) luminance Y of the Fresnel reflectance of `name` at incidence angles `theta_deg`.

    exact: `spectral.fresnel_rgb` (spectral n,k, exact Fresnel, D65 / CIE 1931 → linear sRGB);
    schlick: Schlick 1994 per channel from the sRGB F0 (`brdffit.terms.fresnel.schlick`).
    """
    c = np.cos(np.radians(np.asarray(theta_deg, dtype=np.float64)))
    exact = luminance(spectral.fresnel_rgb(name, c))
    f0 = spectral.f0_rgb(name)
    sch = luminance(np.asarray(fresnel.schlick(f0, c[..., None])))
    return exact, sch


def fresnel_strip(names: Sequence[str], theta_deg):
    """(len(names), len(theta), 3) display sRGB of the reflection colour `fresnel_rgb(name, cos θ)`."""
    c = np.cos(np.radians(np.asarray(theta_deg, dtype=np.float64)))
    return np.stack([spectral.display_srgb(spectral.fresnel_rgb(n, c)) for n in names])


def plot_fresnel(materials: Sequence[str] = FRESNEL_MATERIALS, swatches: Sequence[str] | None = None) -> Figure:
    """Fresnel reflectance vs incidence angle of real materials (spectral n,k from refractiveindex.info).

    Top left: luminance Y of the exact spectral Fresnel reflectance (solid, markers) and of Schlick's
    approximation from the sRGB F0 (dashed), 0–90°, each material in its own colour. Top right: the colour of
    the reflection along the angle (display sRGB). Bottom: F0 swatches (display sRGB) with our linear-sRGB
    numbers, Hoffman's published ones (SIGGRAPH 2013) where known (swatch split: ours left, published right),
    and the database page. `swatches` defaults to `materials` plus the other metals with published values.
    """
    names = [spectral.material(m).name for m in materials]
    if not names:
        raise BrdffitError("plot fresnel: no materials given")
    if swatches is None:
        extra = [n for n in spectral.PUBLISHED_F0 if n not in names and spectral.MATERIALS[n].kind == "conductor"]
        swatches = names + extra
    sw = [spectral.material(m).name for m in swatches]
    theta = np.linspace(0.0, 90.0, 181)

    rows = -(-len(sw) // 6)
    fig = plt.figure(figsize=(13.0, 6.4 + 1.45 * rows), dpi=DPI, layout="constrained")
    gs = fig.add_gridspec(2, 2, height_ratios=[5.0, 1.45 * rows], width_ratios=[1.35, 1.0])
    ax = fig.add_subplot(gs[0, 0])
    stroke = [patheffects.withStroke(linewidth=3.2, foreground="0.15")]
    for i, n in enumerate(names):
        info = spectral.MATERIALS[n]
        exact, sch = fresnel_curves(n, theta)
        col = _line_colour(n)
        ax.plot(
            theta,
            exact,
            color=col,
            lw=2.0,
            marker=_MARKERS[i % len(_MARKERS)],
            markevery=(2 * i, 20),
            ms=6,
            mec="0.15",
            label=info.label,
            gid=f"exact:{n}",
        )
        ax.plot(theta, sch, color=col, lw=1.4, ls="--", gid=f"schlick:{n}")
        ax.lines[-2].set_path_effects(stroke if info.kind == "conductor" else [])
    ax.plot([], [], color="0.3", lw=2.0, label="exact Fresnel, spectral n + ik")
    ax.plot([], [], color="0.3", lw=1.4, ls="--", label="Schlick 1994 from sRGB F0")
    ax.set_xlim(0, 90)
    ax.set_ylim(0, 1.02)
    ax.set_xticks(np.arange(0, 91, 10))
    ax.set_xlabel("incidence angle θ (degrees)")
    ax.set_ylabel("reflectance F(θ), luminance Y of linear sRGB (0–1)")
    ax.set_title("Fresnel reflectance (D65, CIE 1931 2° observer → linear sRGB)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 0.22), ncols=2, framealpha=0.9)

    axs = fig.add_subplot(gs[0, 1])
    strip_theta = np.arange(0.0, 90.5, 1.0)
    strip = fresnel_strip(names, strip_theta)
    axs.imshow(
        strip,
        aspect="auto",
        extent=(-0.5, 90.5, len(names) - 0.5, -0.5),
        interpolation="nearest",
        gid="strip",
    )
    axs.set_yticks(range(len(names)), [spectral.MATERIALS[n].label for n in names])
    axs.set_xticks(np.arange(0, 91, 15))
    axs.set_xlabel("incidence angle θ (degrees)")
    axs.set_title("colour of the reflection F(θ) (display sRGB)")

    axw = fig.add_subplot(gs[1, :])
    _swatch_row(axw, sw)
    return fig


def _swatch_row(ax, names, per_row: int = 6):
    """F0 swatches: ours (left half) | Hoffman 2013 (right half, where published), numbers and page below;
    `per_row` swatches to a row."""
    rows = -(-len(names) // per_row)
    ax.set_xlim(0, per_row)
    ax.set_ylim(-2.2 * rows + 1.0, 1.0)
    ax.set_axis_off()
    ax.set_title("F0 at normal incidence, linear sRGB (R G B): ours (left half) vs Hoffman 2013 (right half)")
    for i, n in enumerate(names):
        info = spectral.MATERIALS[n]
        ours = spectral.f0_rgb(n)
        pub = spectral.PUBLISHED_F0.get(n)
        col, y0 = i % per_row, -2.2 * (i // per_row)
        x0, w, h = col + 0.22, 0.56, 0.9
        if pub is None:
            ax.add_patch(plt.Rectangle((x0, y0 + 0.05), w, h, color=spectral.display_srgb(ours), gid=f"swatch:{n}"))
        else:
            ax.add_patch(plt.Rectangle((x0, y0 + 0.05), w / 2, h, color=spectral.display_srgb(ours), gid=f"swatch:{n}"))
            ax.add_patch(
                plt.Rectangle((x0 + w / 2, y0 + 0.05), w / 2, h, color=spectral.display_srgb(pub), gid=f"published:{n}")
            )
        ax.add_patch(plt.Rectangle((x0, y0 + 0.05), w, h, fill=False, ec="0.3", lw=0.8))
        lines = ["ours " + " ".join(f"{v:.3f}" for v in ours)]
        lines.append("Hoff " + " ".join(f"{v:.3f}" for v in pub) if pub is not None else "Hoff (none)")
        lines.append(info.source)
        ax.text(col + 0.5, y0 - 0.02, info.label, ha="center", va="top", fontsize=9, weight="bold")
        ax.text(
            col + 0.5,
            y0 - 0.3,
            "\n".join(lines),
            ha="center",
            va="top",
            fontsize=8.2,
            linespacing=1.3,
            family="DejaVu Sans Mono",
            gid=f"label:{n}",
        )


# ---------------------------------------------------------------------------------------------------------
# NDFs and shadowing


def phong_exponent(alpha):
    """Phong exponent matched to a Beckmann roughness: n = 2/α² − 2, the inverse of `brdffit.terms.ndf.phong_alpha`
    (Walter et al. 2007, §5.2)."""
    return 2.0 / np.asarray(alpha, dtype=np.float64) ** 2 - 2.0


def matched_ndfs(alpha: float, gtr_gamma: Sequence[float] = (1.0, 3.0)):
    """[(label, key, D(cos_h), Λ(cos_t))] at one matched roughness α: Phong with n = 2/α² − 2 (only for
    α < 1, where n > 0), Beckmann α, GGX α (Walter et al. 2007 use the same α for both), GTR α with each γ
    (Burley 2012; γ = 2 would be GGX)."""
    from brdffit.terms import ndf

    a = float(alpha)
    out = []
    if a < 1.0:
        n = float(phong_exponent(a))
        out.append((f"Phong n = {n:.3g}", "phong", lambda c: ndf.d_phong(c, n), lambda c: ndf.lambda_phong(c, n)))
    out.append(("Beckmann", "beckmann", lambda c: ndf.d_beckmann(c, a), lambda c: ndf.lambda_beckmann(c, a)))
    out.append(("GGX", "ggx", lambda c: ndf.d_ggx(c, a), lambda c: ndf.lambda_ggx(c, a)))
    for g in gtr_gamma:
        g = float(g)
        out.append(
            (
                f"GTR γ = {g:g}",
                f"gtr{g:g}",
                lambda c, g=g: ndf.d_gtr(c, a, g),
                lambda c, g=g: ndf.lambda_gtr(c, a, g),
            )
        )
    return out


_NDF_COLOURS = {"phong": "tab:green", "beckmann": "tab:blue", "ggx": "tab:red"}
_GTR_COLOURS = ("tab:purple", "tab:orange", "tab:brown", "tab:olive")
_STYLES = ("-", "--", ":", "-.")


def _ndf_colour(key: str, gtr_index: int):
    return _NDF_COLOURS.get(key, _GTR_COLOURS[gtr_index % len(_GTR_COLOURS)])


def plot_ndf(roughness: Sequence[float] | float = (0.2, 0.5), gtr_gamma: Sequence[float] = (1.0, 3.0)) -> Figure:
    """Microfacet distributions at matched roughness (`matched_ndfs`), from `brdffit.terms.ndf` and
    `brdffit.terms.shadowing`.

    (a) D(θh) in 1/sr, log scale; (b) Smith masking G1(θ) = 1/(1 + Λ(θ)); (c) masking-shadowing G2 for
    wi = wo at angle θ (the configuration where they differ most), height-correlated 1/(1 + Λi + Λo) (solid)
    vs separable G1(wi) G1(wo) (dotted), at the first roughness; (d) the lobes D(θh)/D(0) in polar form.
    Colour: distribution; line style: roughness.
    """
    from brdffit.terms import shadowing

    rough = [float(roughness)] if np.ndim(roughness) == 0 else [float(r) for r in roughness]
    if not rough or any(not 0.0 < r <= 1.5 for r in rough):
        raise BrdffitError(f"roughness must be in (0, 1.5], got {rough}")
    theta = np.linspace(0.0, 89.75, 360)
    c = np.cos(np.radians(theta))
    fig = plt.figure(figsize=(13.0, 10.0), dpi=DPI, layout="constrained")
    gs = fig.add_gridspec(2, 2)
    axd = fig.add_subplot(gs[0, 0])
    axg1 = fig.add_subplot(gs[0, 1])
    axg2 = fig.add_subplot(gs[1, 0])
    axp = fig.add_subplot(gs[1, 1], projection="polar")
    dmax = 0.0
    for j, a in enumerate(rough):
        ls = _STYLES[j % len(_STYLES)]
        gi = 0
        for label, key, d_fn, lam_fn in matched_ndfs(a, gtr_gamma):
            col = _ndf_colour(key, gi)
            gi += key.startswith("gtr")
            d = np.asarray(d_fn(c))
            dmax = max(dmax, float(d.max()))
            # Phong ≈ Beckmann at matched roughness: sparse markers keep it visible under Beckmann's line
            mk = dict(marker="o", ms=4.5, markevery=(8 * j, 24)) if key == "phong" else {}
            axd.plot(theta, d, color=col, ls=ls, lw=1.7, label=f"{label}, α = {a:g}", gid=f"D:{key}:{a:g}", **mk)
            g1 = np.asarray(shadowing.g1_smith(lam_fn(c)))
            axg1.plot(theta, g1, color=col, ls=ls, lw=1.7, label=f"{label}, α = {a:g}", gid=f"G1:{key}:{a:g}", **mk)
            d0 = float(np.asarray(d_fn(1.0)))
            th = np.concatenate([-theta[::-1], theta])
            axp.plot(
                np.radians(th),
                np.concatenate([d[::-1], d]) / d0,
                color=col,
                ls=ls,
                lw=1.5,
                gid=f"polar:{key}:{a:g}",
            )
            if j == 0:
                lam = lam_fn(c)
                hc = np.asarray(shadowing.g2_height_correlated(lam, lam))
                sep = np.asarray(shadowing.g2_separable(lam, lam))
                axg2.plot(theta, hc, color=col, lw=1.8, label=f"{label}: height-correlated", gid=f"G2hc:{key}", **mk)
                axg2.plot(theta, sep, color=col, lw=1.4, ls=":", label=f"{label}: separable", gid=f"G2sep:{key}")
    axd.set_yscale("log")
    axd.set_ylim(1e-3, dmax * 2.0)
    axd.set_xlim(0, 90)
    axd.set_xticks(np.arange(0, 91, 15))
    axd.set_xlabel("half-vector angle θh (degrees)")
    axd.set_ylabel("D(θh) (1/sr)")
    axd.set_title("(a) normal distributions at matched roughness")
    axd.grid(alpha=0.3, which="both")
    axd.legend(fontsize=8, ncols=2, loc="upper right")

    axg1.set_xlim(0, 90)
    axg1.set_ylim(0, 1.02)
    axg1.set_xticks(np.arange(0, 91, 15))
    axg1.set_xlabel("direction angle θ from the normal (degrees)")
    axg1.set_ylabel("Smith masking G1(θ) = 1/(1 + Λ(θ)) (0–1)")
    axg1.set_title("(b) Smith masking G1")
    axg1.grid(alpha=0.3)
    axg1.legend(fontsize=8, ncols=2, loc="lower left")

    axg2.set_xlim(0, 90)
    axg2.set_ylim(0, 1.02)
    axg2.set_xticks(np.arange(0, 91, 15))
    axg2.set_xlabel("θi = θo = θ, wi = wo (degrees)")
    axg2.set_ylabel("masking-shadowing G2 (0–1)")
    axg2.set_title(f"(c) G2 at α = {rough[0]:g}: height-correlated vs separable")
    axg2.grid(alpha=0.3)
    axg2.legend(fontsize=8, ncols=2, loc="lower left")

    axp.set_theta_zero_location("N")
    axp.set_theta_direction(-1)
    axp.set_thetamin(-90)
    axp.set_thetamax(90)
    axp.set_rlim(0, 1.05)
    axp.set_title("(d) lobes in polar form: radius D(θh)/D(0), angle θh (degrees)", pad=12)
    handles = [
        matplotlib.lines.Line2D([], [], color="0.3", ls=_STYLES[j % 4], label=f"α = {a:g}") for j, a in enumerate(rough)
    ]
    axp.legend(handles=handles, loc="lower left", bbox_to_anchor=(-0.05, 0.0), fontsize=9)
    fig.suptitle("Microfacet NDFs: Phong n = 2/α² − 2, Beckmann α, GGX α, GTR(α, γ)")
    return fig


# ---------------------------------------------------------------------------------------------------------
# Fits: (model, params) pairs or results.jsonl records


def _as_fit(fit):
    """(Model, params dict of arrays) from a (model or name, params) pair, a results.jsonl record (dict with
    'model' and 'params') or an object with .model/.params (brdffit.fit.FitResult)."""
    return _as_fit_labelled(fit)[:2]


def _as_fit_labelled(fit):
    """(Model, params, label): the label is the model name, with the record's Ngan error when it has one."""
    from brdffit.models import Model, get_model

    error = None
    if isinstance(fit, dict):
        if "model" not in fit or "params" not in fit:
            raise BrdffitError("a fit record needs the keys 'model' and 'params' (a results.jsonl line)")
        model, params, error = fit["model"], fit["params"], fit.get("error")
    elif hasattr(fit, "model") and hasattr(fit, "params"):
        model, params, error = fit.model, fit.params, getattr(fit, "error", None)
    else:
        model, params = fit
    if not isinstance(model, Model):
        model = get_model(str(model))
    full = model.params_from({k: v for k, v in params.items() if k in model.param_names})
    label = model.name if error is None else f"{model.name} (Ngan E = {float(error):.4g})"
    return model, full, label


def _labelled_fits(fits):
    out = [_as_fit_labelled(f) for f in fits]
    seen: dict[str, int] = {}
    for i, (m, p, label) in enumerate(out):
        seen[label] = seen.get(label, 0) + 1
        if seen[label] > 1:
            out[i] = (m, p, f"{label} [{seen[label]}]")
    return out


def _eval(model, params, wi, wo):
    return np.asarray(model.eval(params, jnp.asarray(wi), jnp.asarray(wo)), dtype=np.float64)


def _material_name(material) -> str:
    return getattr(material, "name", str(material))


# ---------------------------------------------------------------------------------------------------------
# Lobes in the plane of incidence


def incidence_plane(theta_i_deg: float, theta_o_deg):
    """wi, wo in the plane of incidence (xz): wi = (−sin θi, 0, cos θi) (light on the left), wo = (sin θo, 0,
    cos θo) for signed θo ∈ [−90°, 90°]; the mirror direction is θo = +θi."""
    ti = np.radians(theta_i_deg)
    to = np.radians(np.asarray(theta_o_deg, dtype=np.float64))
    wo = np.stack([np.sin(to), np.zeros_like(to), np.cos(to)], axis=-1)
    wi = np.broadcast_to(np.array([-np.sin(ti), 0.0, np.cos(ti)]), wo.shape)
    return wi, wo


def lobe_values(f_rgb, theta_i_deg: float, cosine: bool = False, channel: str = "Y"):
    """The plotted quantity: luminance (or channel) of f, times cos θi when `cosine`."""
    v = luminance(f_rgb, channel)
    return v * np.cos(np.radians(theta_i_deg)) if cosine else v


def plot_lobe(
    material,
    fits: Sequence = (),
    theta_i: Sequence[float] = (30, 60),
    log: bool = False,
    cosine: bool = False,
    channel: str = "Y",
    n_theta: int = 361,
) -> Figure:
    """BRDF Explorer-style lobes in the plane of incidence: data (black) vs fitted models, for each θi.

    Top row: polar plots (radius = value; the light comes from the left, the mirror direction is at +θi).
    Bottom row: the same curves in cartesian form against the signed outgoing angle θo. `log` uses a log
    value axis (polar: decades above 1e-4 × the data peak), `cosine` plots f·cos θi. `material` is a
    `brdffit.data.sources.Material` (or anything with `.evaluate(wi, wo)` and `.name`); `fits` are (model,
    params) pairs, results.jsonl records or FitResults.
    """
    theta_i = [float(t) for t in theta_i]
    if not theta_i or any(not 0 <= t < 90 for t in theta_i):
        raise BrdffitError(f"theta-i must be angles in [0, 90) degrees, got {theta_i}")
    fits = _labelled_fits(fits)
    theta_o = np.linspace(-89.5, 89.5, n_theta)
    ncol = len(theta_i)
    fig = plt.figure(figsize=(5.6 * ncol + 0.6, 8.0), dpi=DPI, layout="constrained")
    gs = fig.add_gridspec(2, ncol, height_ratios=[0.58, 1.0])
    qty = ("f·cos θi" if cosine else "f") + ("" if channel == "Y" else f" ({channel})")
    unit = "(1/sr)"
    name = _material_name(material)
    for j, ti in enumerate(theta_i):
        wi, wo = incidence_plane(ti, theta_o)
        curves = [
            (
                "data: " + name,
                lobe_values(np.asarray(material.evaluate(jnp.asarray(wi), jnp.asarray(wo))), ti, cosine, channel),
                "black",
                2.4,
                "-",
            )
        ]
        for k, (model, params, label) in enumerate(fits):
            v = lobe_values(_eval(model, params, wi, wo), ti, cosine, channel)
            curves.append((label, v, _MODEL_COLOURS[k % len(_MODEL_COLOURS)], 1.6, "--" if k % 2 else "-"))
        peak = max(float(np.nanmax(c[1])) if np.any(np.isfinite(c[1])) else 0.0 for c in curves)
        floor = max(peak, 1e-12) * 1e-4

        axp = fig.add_subplot(gs[0, j], projection="polar")
        axp.set_theta_zero_location("N")
        axp.set_theta_direction(-1)
        axp.set_thetamin(-90)
        axp.set_thetamax(90)
        for label, v, col, lw, ls in curves:
            r = np.log10(np.maximum(v, floor) / floor) if log else v
            axp.plot(np.radians(theta_o), r, color=col, lw=lw, ls=ls, label=label, gid=f"polar:{label}")
        if log:
            decades = np.arange(0, 5, 2)
            axp.set_rticks(decades, [f"{floor * 10.0**d:.0e}" for d in decades])
        axp.plot([np.radians(-ti)] * 2, [0, axp.get_rmax()], color="goldenrod", lw=1.2, gid="light")
        axp.plot([np.radians(ti)] * 2, [0, axp.get_rmax()], color="0.5", lw=0.8, ls=":", gid="mirror")
        rlab = f"log {qty} {unit}" if log else f"{qty} {unit}"
        axp.set_title(
            f"θi = {ti:g}°, polar: angle = outgoing θo (degrees), radius = {rlab}\n"
            "gold line: light direction; dotted: mirror direction",
            pad=8,
            fontsize=10,
        )
        axp.tick_params(axis="y", labelsize=8)

        axc = fig.add_subplot(gs[1, j])
        for label, v, col, lw, ls in curves:
            axc.plot(theta_o, v, color=col, lw=lw, ls=ls, label=label, gid=f"cart:{label}")
        axc.axvline(ti, color="0.5", lw=0.8, ls=":")
        if log:
            axc.set_yscale("log")
            axc.set_ylim(bottom=floor)
        else:
            axc.set_ylim(bottom=0)
        axc.set_xlim(-90, 90)
        axc.set_xticks(np.arange(-90, 91, 30))
        axc.set_xlabel("outgoing angle θo in the plane of incidence (degrees)")
        axc.set_ylabel(f"{qty} {unit}")
        axc.set_title(f"θi = {ti:g}°")
        axc.grid(alpha=0.3, which="both")
        axc.legend(loc="upper left", framealpha=0.9)
    fig.suptitle(f"{name}: BRDF in the plane of incidence ({'luminance Y' if channel == 'Y' else channel})")
    return fig


# ---------------------------------------------------------------------------------------------------------
# θh × θd slices


def slice_directions(n: int = 90, phi_d_deg: float = 90.0):
    """Bin-centre grid θh, θd ∈ (0°, 90°) (uniform, n × n) at φh = 0, φd = `phi_d_deg`, and its (wi, wo) by
    Rusinkiewicz 1998 (`brdffit.geometry.half_diff_to_io`); rows are θh, columns θd. Returns (θh°, θd°, wi,
    wo, above) with `above` False where a direction is below the horizon."""
    from brdffit.geometry import half_diff_to_io

    t = (np.arange(n) + 0.5) / n * 90.0
    th, td = np.meshgrid(np.radians(t), np.radians(t), indexing="ij")
    wi, wo = half_diff_to_io(jnp.asarray(th), 0.0, jnp.asarray(td), np.radians(phi_d_deg))
    wi, wo = np.asarray(wi), np.asarray(wo)
    return t, t, wi, wo, (wi[..., 2] > 0) & (wo[..., 2] > 0)


def slice_images(material, fit, n: int = 90, channel: str = "Y"):
    """(data, model, model − data) images (n × n, rows θh, columns θd, φd = 90°) in 1/sr; NaN below the
    horizon and where the data is invalid."""
    model, params = _as_fit(fit)
    _, _, wi, wo, ok = slice_directions(n)
    data = luminance(np.asarray(material.evaluate(jnp.asarray(wi), jnp.asarray(wo))), channel)
    mod = luminance(_eval(model, params, wi, wo), channel)
    data = np.where(ok & np.isfinite(data) & (data >= 0), data, np.nan)
    mod = np.where(ok, mod, np.nan)
    return data, mod, mod - data


def plot_slice(material, fit, n: int = 90, channel: str = "Y") -> Figure:
    """θh × θd image at φd = 90° (φh = 0): data | model | model − data, log colour scales.

    Data and model share one logarithmic colour scale (1/sr); the difference uses a symmetric log scale
    (linear within 1e-3 × the data's 99th percentile). Grey: below the horizon or no valid data.
    """
    model, params = _as_fit(fit)
    data, mod, diff = slice_images(material, (model, params), n, channel)
    pos = np.concatenate([data[np.isfinite(data) & (data > 0)], mod[np.isfinite(mod) & (mod > 0)]])
    if pos.size == 0:
        raise BrdffitError(f"plot slice: {_material_name(material)} has no positive values in the slice")
    vmax = float(np.max(pos))
    vmin = max(float(np.percentile(pos, 1)), vmax * 1e-6)
    dmax = float(np.nanmax(np.abs(diff))) if np.any(np.isfinite(diff)) else 1.0
    lin = max(vmax * 1e-3, dmax * 1e-4, 1e-12)
    qty = "f" if channel == "Y" else f"f ({channel})"
    cmap = plt.get_cmap("magma").with_extremes(bad="0.75")
    dcmap = plt.get_cmap("RdBu_r").with_extremes(bad="0.75")

    fig, axes = plt.subplots(1, 3, figsize=(15.5, 5.0), dpi=DPI, layout="constrained")
    ext = (0, 90, 90, 0)  # x: θd, y: θh (0 at the top, like the MERL layout)
    panels = [
        (data, f"data: {_material_name(material)}", mcolors.LogNorm(vmin, vmax), cmap, f"{qty} (1/sr)"),
        (mod, f"model: {model.name}", mcolors.LogNorm(vmin, vmax), cmap, f"{qty} (1/sr)"),
        (diff, "model − data", mcolors.SymLogNorm(lin, vmin=-dmax, vmax=dmax), dcmap, "model − data (1/sr)"),
    ]
    for ax, (img, title, norm, cm, cb) in zip(axes, panels, strict=True):
        im = ax.imshow(
            np.ma.masked_invalid(img),
            extent=ext,
            origin="upper",
            norm=norm,
            cmap=cm,
            aspect="equal",
            interpolation="nearest",
            gid=title.split(":")[0],
        )
        ax.set_xlabel("θd (degrees)")
        ax.set_ylabel("θh (degrees)")
        ax.set_xticks(np.arange(0, 91, 15))
        ax.set_yticks(np.arange(0, 91, 15))
        ax.set_title(title)
        fig.colorbar(im, ax=ax, shrink=0.9, label=cb)
    fig.suptitle(f"θh × θd slice at φd = 90° ({'luminance Y' if channel == 'Y' else channel})")
    return fig
