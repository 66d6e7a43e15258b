"""Fresnel reflectance of real materials: exact spectral Fresnel vs Schlick, the reflection colour along the
angle, and F0 swatches against Hoffman 2013."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib import colors as mcolors
from matplotlib import patheffects
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from brdffit import spectral
from brdffit.errors import BrdffitError
from brdffit.plots._style import LUMINANCE, luminance, new_figure, styled
from brdffit.terms import fresnel

#: The classic Fresnel figure (Hoffman 2013; Real-Time Rendering 4th ed. Fig. 9.19): three metals, three
#: dielectrics.
FRESNEL_MATERIALS = ("copper", "aluminium", "iron", "diamond", "glass", "water")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">")


def _line_colour(name: str):
    """A material's own colour for a line on white: the hue and saturation of its linear-sRGB F0 (saturation
    raised 1.6× so copper and gold read as such), with a brightness that keeps the order of the F0 luminance
    but stays visible on white (value 0.2–0.72); dielectrics come out as greys."""
    f0 = np.clip(spectral.f0_rgb(name), 0.0, 1.0)
    h, sat, _ = mcolors.rgb_to_hsv(f0 / max(float(f0.max()), 1e-6))
    y = float(np.clip(f0 @ LUMINANCE, 0.0, 1.0))
    value = 0.2 + 0.52 * y**0.5
    return tuple(mcolors.hsv_to_rgb((h, min(1.0, 1.6 * sat), value)))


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


@styled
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
    fig = new_figure((13.0, 6.4 + 1.45 * rows))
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
            ax.add_patch(Rectangle((x0, y0 + 0.05), w, h, color=spectral.display_srgb(ours), gid=f"swatch:{n}"))
        else:
            ax.add_patch(Rectangle((x0, y0 + 0.05), w / 2, h, color=spectral.display_srgb(ours), gid=f"swatch:{n}"))
            ax.add_patch(
                Rectangle((x0 + w / 2, y0 + 0.05), w / 2, h, color=spectral.display_srgb(pub), gid=f"published:{n}")
            )
        ax.add_patch(Rectangle((x0, y0 + 0.05), w, h, fill=False, ec="0.3", lw=0.8))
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

