"""BRDF lobes in the plane of incidence (BRDF Explorer style): data vs fitted models, polar and cartesian."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from brdffit.errors import BrdffitError
from brdffit.plots._fits import eval_fit, labelled_fits, material_name, material_values
from brdffit.plots._style import MODEL_COLOURS, luminance, new_figure, styled


def incidence_plane(theta_i_deg: float, theta_o_deg, phi_deg: float = 0.0):
    """wi, wo in the plane of incidence at azimuth φ (the xz plane for φ = 0, rotated by φ about the normal;
    for an anisotropic material φ = 0 runs along its tangent, φ = 90° across it): wi = (−sin θi u, cos θi)
    (light on the left), wo = (sin θo u, cos θo), u = (cos φ, sin φ), for signed θo ∈ [−90°, 90°]; the mirror
    direction is θo = +θi."""
    ti = np.radians(theta_i_deg)
    to = np.radians(np.asarray(theta_o_deg, dtype=np.float64))
    c, s = np.cos(np.radians(phi_deg)), np.sin(np.radians(phi_deg))
    wo = np.stack([np.sin(to) * c, np.sin(to) * s, np.cos(to)], axis=-1)
    wi = np.broadcast_to(np.array([-np.sin(ti) * c, -np.sin(ti) * s, np.cos(ti)]), wo.shape)
    return wi, wo


def lobe_values(f_rgb, theta_i_deg: float, cosine: bool = False, channel: str = "Y"):
    """The plotted quantity: luminance (or channel) of f, times cos θi when `cosine`."""
    v = luminance(f_rgb, channel)
    return v * np.cos(np.radians(theta_i_deg)) if cosine else v


@styled
def plot_lobe(
    material,
    fits: Sequence = (),
    theta_i: Sequence[float] = (30, 60),
    log: bool = False,
    cosine: bool = False,
    channel: str = "Y",
    n_theta: int = 361,
    planes: Sequence[float] = (0.0,),
) -> Figure:
    """BRDF Explorer-style lobes in the plane of incidence: data (black) vs fitted models, for each θi and each
    plane azimuth φ of `planes` (`incidence_plane`; an anisotropic material's lobes in two planes: (0, 90),
    along and across its tangent), one column per (φ, θi).

    Top row: polar plots (radius = value; the light comes from the left, the mirror direction is at +θi).
    Bottom row: the same curves in cartesian form against the signed outgoing angle θo. `log` uses a log
    value axis (polar: decades above 1e-4 × the data peak), `cosine` plots f·cos θi. `material` is a
    `brdffit.data.sources.Material` (or anything with `.evaluate(wi, wo)` and `.name`); `fits` are (model,
    params) pairs, results.jsonl records or FitResults.
    """
    theta_i = [float(t) for t in theta_i]
    if not theta_i or any(not 0 <= t < 90 for t in theta_i):
        raise BrdffitError(f"theta-i must be angles in [0, 90) degrees, got {theta_i}")
    planes = [float(p) for p in planes]
    if not planes:
        raise BrdffitError("plot lobe needs at least one plane azimuth")
    fits = labelled_fits(fits)
    theta_o = np.linspace(-89.5, 89.5, n_theta)
    columns = [(ti, ph) for ph in planes for ti in theta_i]
    named = planes != [0.0]  # name the plane in the titles when it is not the single default one
    ncol = len(columns)
    fig = new_figure((5.6 * ncol + 0.6, 8.0))
    gs = fig.add_gridspec(2, ncol, height_ratios=[0.58, 1.0])
    qty = ("f·cos θi" if cosine else "f") + ("" if channel == "Y" else f" ({channel})")
    unit = "(1/sr)"
    name = material_name(material)
    for j, (ti, ph) in enumerate(columns):
        where = f"θi = {ti:g}°" + (f", plane φ = {ph:g}°" if named else "")
        wi, wo = incidence_plane(ti, theta_o, ph)
        curves = [
            (
                "data: " + name,
                lobe_values(material_values(material, wi, wo), ti, cosine, channel),
                "black",
                2.4,
                "-",
            )
        ]
        for k, (model, params, label) in enumerate(fits):
            v = lobe_values(eval_fit(model, params, wi, wo), ti, cosine, channel)
            curves.append((label, v, MODEL_COLOURS[k % len(MODEL_COLOURS)], 1.6, "--" if k % 2 else "-"))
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
            f"{where}, polar: angle = outgoing θo (degrees),\nradius = {rlab}; gold line: light direction; "
            "dotted: mirror direction" if named else
            f"{where}, polar: angle = outgoing θo (degrees), radius = {rlab}\n"
            "gold line: light direction; dotted: mirror direction",
            pad=8,
            fontsize=10,
        )
        axp.tick_params(axis="y", labelsize=8)

        axc = fig.add_subplot(gs[1, j])
        for label, v, col, lw, ls in curves:
            axc.plot(theta_o, v, color=col, lw=lw, ls=ls, label=label, gid=f"cart:{label}")
        axc.axvline(ti, color="0.5", lw=0.8, ls=":")
        if log:  # both limits: a curve that underflows to 0 would stretch the autoscaled top by its log margin
            axc.set_yscale("log")
            axc.set_ylim(floor, max(peak, 1e-12) * 3.0)
        else:
            axc.set_ylim(bottom=0)
        axc.set_xlim(-90, 90)
        axc.set_xticks(np.arange(-90, 91, 30))
        axc.set_xlabel("outgoing angle θo in the plane of incidence (degrees)")
        axc.set_ylabel(f"{qty} {unit}")
        axc.set_title(where)
        axc.grid(alpha=0.3, which="both")
        axc.legend(loc="upper left", framealpha=0.9)
    planes_txt = ""
    if named:
        planes_txt = " at azimuth φ = " + ", ".join(f"{p:g}°" for p in planes) + " (0°: along the tangent x)"
    fig.suptitle(f"{name}: BRDF in the plane of incidence{planes_txt} "
                 f"({'luminance Y' if channel == 'Y' else channel})")
    return fig
