"""Figures of `brdffit report`: the sorted-error plot, half-vector vs mirror lobes, one vs two GGX lobes,
ours vs published fits, and the per-material slices, lobes and sphere renders (`brdffit.plots`,
`brdffit.render.compare`).

Every figure is a small PNG (dpi ≈ 100, palette-quantized when that is smaller — except the sphere renders,
whose smooth shading a palette would band), so a report folder stays a
few MB even with its self-contained `index.html` (which embeds them again). Figures are built with the object
API (`matplotlib.figure.Figure`, no pyplot state), so no backend is chosen here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from brdffit.report.cache import data_identity

DPI = 100
_PALETTE = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
    "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#393b79", "#ad494a",
)  # fmt: skip
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">", "p")
CLASS_COLOURS = {
    "diffuse": "#7f7f7f",
    "plastic": "#1f77b4",
    "metal": "#d4a017",
    "fabric": "#2ca02c",
    "paint": "#d62728",
    "other": "#9467bd",
}


def _plain_log(ax, x: bool = True, y: bool = True) -> None:
    """Log axes labelled with plain numbers at 1, 2, 5 × 10^k (only 10^k over wide ranges); call after the
    limits are set."""
    from matplotlib import ticker

    fmt = ticker.FuncFormatter(lambda v, _: f"{v:.3g}")
    for on, axis, lims in ((x, ax.xaxis, ax.get_xlim()), (y, ax.yaxis, ax.get_ylim())):
        if not on:
            continue
        decades = np.log10(max(lims) / max(min(lims), 1e-300))
        subs = (1.0, 1.5, 2.0, 3.0, 5.0, 7.0) if decades < 1.0 else (1.0, 2.0, 5.0) if decades <= 2.5 else (1.0,)
        axis.set_major_locator(ticker.LogLocator(10.0, subs=subs))
        axis.set_major_formatter(fmt)
        axis.set_minor_formatter(ticker.NullFormatter())


def model_style(models: list[str]) -> dict[str, dict]:
    """A fixed colour and marker per model (the order of `models`), shared by every figure of a report."""
    return {m: {"color": _PALETTE[i % len(_PALETTE)], "marker": _MARKERS[i % len(_MARKERS)]} for i, m in
            enumerate(models)}


def shrink_png(path) -> None:
    """Re-save a PNG with a 256-colour palette when that is smaller (plots lose nothing visible)."""
    from PIL import Image

    path = Path(path)
    before = path.stat().st_size
    with Image.open(path) as im:
        rgb = im.convert("RGB")
    q = rgb.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    tmp = path.with_suffix(".q.png")
    q.save(tmp, optimize=True)
    if tmp.stat().st_size < before:
        tmp.replace(path)
    else:
        tmp.unlink()


def save(fig, path, dpi: int = DPI) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    shrink_png(path)
    return path


# ---------------------------------------------------------------------------------------------------------
# Table figures


def sorted_errors(materials, errors: dict, models, sort_model: str, style, path) -> Path:
    """Ngan et al. 2005-style plot: materials on x sorted by `sort_model`'s error, one curve per model, log y.

    errors: {(material, model): Ngan error}; missing pairs are gaps in the curves."""
    order = sorted(materials, key=lambda m: errors.get((m, sort_model), np.inf))
    n = len(order)
    width = float(np.clip(6.0 + 0.1 * n, 9.0, 15.0))
    fig = Figure(figsize=(width, 5.6), layout="constrained")
    ax = fig.subplots()
    x = np.arange(n)
    medians = {m: np.nanmedian([errors.get((k, m), np.nan) for k in order]) for m in models}
    vals = np.array([v for v in errors.values() if np.isfinite(v) and v > 0])
    # an (almost) exact fit would stretch the log axis over many decades: draw it at a floor, marked
    floor = 0.5 * float(vals[vals >= 1e-3 * np.median(vals)].min()) if vals.size else 1e-6
    clipped = []
    for m in sorted(models, key=lambda k: medians[k]):
        y = np.array([errors.get((k, m), np.nan) for k in order], dtype=float)
        for i in np.flatnonzero(y < floor):
            clipped.append((i, m, y[i]))
        y = np.where(y < floor, floor, y)
        st = style[m]
        top = m == sort_model
        lw, ms, col = (2.6, 4.5, "black") if top else (1.1, 3.2, st["color"])
        ax.plot(x, y, color=col, marker=st["marker"], ms=ms, lw=lw, alpha=1.0 if top else 0.85, zorder=10 if top else 2,
                ls="--" if m == "lambert" else "-",
                markevery=max(1, n // 25), label=f"{m} (median {medians[m]:.3g})", gid=f"sorted:{m}")
    for j, (i, m, v) in enumerate(sorted(clipped)):  # stacked, so that labels of neighbouring points do not overlap
        ax.plot([i], [floor], marker="v", ms=9, color="black" if m == sort_model else style[m]["color"], zorder=11)
        ax.annotate(f"{m}: {v:.1e} (below the axis)", (i, floor), xytext=(8, 26 + 17 * j), textcoords="offset points",
                    fontsize=8, zorder=12, bbox={"fc": "white", "ec": "0.6", "alpha": 0.9, "pad": 2},
                    arrowprops={"arrowstyle": "-", "color": "0.5", "lw": 0.8})
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor / 1.3)
    _plain_log(ax, x=False)
    ax.set_xlim(-0.5, n - 0.5)
    ax.set_xticks(x, order, rotation=90, fontsize=float(np.clip(260.0 / max(n, 1), 5.0, 9.0)))
    ax.set_ylabel("Ngan error E (docs/metric.md; log scale)")
    ax.set_xlabel(f"material, sorted by the {sort_model} error")
    ax.set_title(f"Fitting error per material and model\n(sorted by {sort_model}, as in Ngan et al. 2005)")
    ax.grid(alpha=0.3, which="both", axis="y")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8.5, title="model (lowest median first)",
              title_fontsize=8.5)
    return save(fig, path)


def _diagonal_log_axes(ax, values, colour) -> None:
    """Square log-log axes spanning the finite positive `values` (with a margin) and the y = x diagonal."""
    v = values[np.isfinite(values) & (values > 0)]
    lo, hi = float(v.min()) * 0.8, float(v.max()) * 1.25
    ax.plot([lo, hi], [lo, hi], color=colour, lw=1, ls="--")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    _plain_log(ax)


def half_vs_mirror(pairs, errors: dict, materials, classes: dict, path) -> Path | None:
    """Scatter per pairing: mirror-lobe error (x) vs half-vector-lobe error (y), log-log, points by class."""
    pairs = [p for p in pairs if any((m, p[0]) in errors and (m, p[1]) in errors for m in materials)]
    if not pairs:
        return None
    fig = Figure(figsize=(4.3 * len(pairs) + 0.4, 5.1), layout="constrained")
    axes = fig.subplots(1, len(pairs), squeeze=False)
    for ax, (half, mirror) in zip(axes[0], pairs, strict=True):
        mats = [m for m in materials if np.isfinite(errors.get((m, half), np.nan))
                and np.isfinite(errors.get((m, mirror), np.nan))]
        xs = np.array([errors[(m, mirror)] for m in mats])
        ys = np.array([errors[(m, half)] for m in mats])
        for cls, col in CLASS_COLOURS.items():
            sel = np.array([classes.get(m) == cls for m in mats], dtype=bool)
            if sel.any():
                ax.scatter(xs[sel], ys[sel], s=18, color=col, label=cls, alpha=0.85, edgecolor="none")
        _diagonal_log_axes(ax, np.concatenate([xs, ys]), "0.4")
        wins = int(np.sum(ys < xs))
        ratio = float(np.median(ys / xs))
        ax.set_title(f"{half} vs {mirror}\nhalf-vector lower on {wins}/{len(mats)}, median ratio {ratio:.3g}",
                     fontsize=10)
        ax.set_xlabel(f"{mirror} error (mirror lobe)")
        ax.set_ylabel(f"{half} error (half-vector lobe)")
        ax.text(0.97, 0.04, "below the diagonal:\nhalf-vector fits better", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=8, color="0.3")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(loc="upper left", fontsize=8)
    title = "Half-vector vs mirror lobes: Ngan error of each material (log-log)"
    fig.suptitle(title if len(pairs) > 1 else "Half-vector vs mirror lobes\n(Ngan error per material, log-log)",
                 fontsize=11)
    return save(fig, path)


def two_lobes(materials, errors: dict, classes: dict, path, one: str, two: str) -> Path | None:
    """Ratio E(two lobes) / E(one lobe) per material, grouped by class (1 = no gain, 0.5 = error halved)."""
    mats = [m for m in materials if np.isfinite(errors.get((m, one), np.nan))
            and np.isfinite(errors.get((m, two), np.nan)) and errors[(m, one)] > 0]
    if not mats:
        return None
    present = [c for c in CLASS_COLOURS if any(classes.get(m) == c for m in mats)]
    fig = Figure(figsize=(1.3 * len(present) + 3.2, 4.4), layout="constrained")
    ax = fig.subplots()
    rng = np.random.default_rng(0)
    for i, cls in enumerate(present):
        r = np.array([errors[(m, two)] / errors[(m, one)] for m in mats if classes.get(m) == cls])
        xj = i + rng.uniform(-0.18, 0.18, r.size)
        ax.scatter(xj, r, s=20, color=CLASS_COLOURS[cls], alpha=0.85, edgecolor="none")
        med = float(np.median(r))
        ax.plot([i - 0.3, i + 0.3], [med, med], color="black", lw=2)
        ax.text(i + 0.32, med, f"{med:.2f}", va="center", fontsize=8.5)
    ax.axhline(1.0, color="0.4", lw=1, ls="--")
    ax.set_xticks(range(len(present)),
                  [f"{c}\n(n = {sum(classes.get(m) == c for m in mats)})" for c in present])
    top = max(1.05, float(max(errors[(m, two)] / errors[(m, one)] for m in mats)) + 0.03)
    ax.set_ylim(0, top)
    ax.set_ylabel(f"error ratio {two} / {one}")
    ax.set_title(f"Two GGX lobes ({two}) vs one ({one}) per material class\n"
                 "bar: class median; below 1: the second lobe helps", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    return save(fig, path)


def _panel_grid(n: int):
    """A figure with n square scatter panels, at most 4 per row (the unused cells blank): (fig, axes 2-D)."""
    ncol = min(4, n)
    nrow = -(-n // ncol)
    fig = Figure(figsize=(3.4 * ncol + 0.3, 3.5 * nrow + 0.6), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    return fig, axes


def published_scatter(pub_models, materials, errors, published, published_gb, path) -> Path | None:
    """Per Ngan model: our error (y) vs the published params' error (x), raw and with G, B rescaled."""
    panels = [m for m in pub_models if any((k, m) in published and (k, m) in errors for k in materials)]
    if not panels:
        return None
    fig, axes = _panel_grid(len(panels))
    for ax, model in zip(axes.ravel(), panels, strict=False):
        mats = [k for k in materials if (k, model) in published and np.isfinite(errors.get((k, model), np.nan))]
        ours = np.array([errors[(k, model)] for k in mats])
        raw = np.array([published[(k, model)] for k in mats])
        gb = np.array([published_gb[(k, model)] for k in mats])
        ax.scatter(raw, ours, s=12, color="0.55", label="published as given", edgecolor="none")
        ax.scatter(gb, ours, s=12, color="tab:blue", label="published, G,B × 1.15, 1.66", edgecolor="none")
        _diagonal_log_axes(ax, np.concatenate([ours, raw, gb]), "0.3")
        ax.set_title(f"{model}: ours lower on {int(np.sum(ours < np.minimum(raw, gb)))}/{len(mats)}",
                     fontsize=9.5)
        ax.set_xlabel("published params' error", fontsize=9)
        ax.set_ylabel("our fit's error", fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(loc="upper left", fontsize=7.5)
    fig.suptitle("Our fits vs the published Ngan et al. 2005 params\nsame data, same metric; below the diagonal: "
                 "ours lower", fontsize=10.5)
    return save(fig, path)


def later_scatter(table, rows, path) -> Path | None:
    """Per published set after Ngan and scoring metric (`table.later_comparison` rows): our error (y) vs the
    published params' error (x), one point per material."""
    from brdffit.report.table import later_pairs

    rows = [r for r in rows if r["n"]]
    if not rows:
        return None
    fig, axes = _panel_grid(len(rows))
    for ax, r in zip(axes.ravel(), rows, strict=False):
        _, ours, pub, _ = later_pairs(table, r["source"], r["model"], r["metric"])
        ax.scatter(pub, ours, s=12, color="tab:blue", edgecolor="none")
        _diagonal_log_axes(ax, np.concatenate([ours, pub]), "0.3")
        metric = "E1" if r["metric"] == "ngan" else "E2"
        ax.set_title(f"{r['source'].replace(' et al.', '')}: {r['model']}\n{metric}; ours lower on "
                     f"{int(np.sum(ours <= pub))}/{len(ours)}", fontsize=9)
        ax.set_xlabel(f"published params' {metric}", fontsize=9)
        ax.set_ylabel(f"our fit's {metric}", fontsize=9)
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("Our fits vs the published fits after Ngan (Löw et al. 2012, Bagher et al. 2012)\nsame data; each "
                 "scored with the metric it was fitted with (Bagher's: both); below the diagonal: ours lower",
                 fontsize=10.5)
    return save(fig, path)


# ---------------------------------------------------------------------------------------------------------
# Per-material figures


def material_slice(material, record, path) -> Path:
    """θh × θd slice at φd = 90°: data | fit | difference (`brdffit.plots.plot_slice`)."""
    from brdffit import plots

    fig = plots.plot_slice(material, record)
    fig.set_size_inches(13.5, 4.3)
    fig.suptitle(f"{material.name}: θh × θd slice at φd = 90°, best fit {record['model']} "
                 f"(Ngan E = {float(record['error']):.3g}); luminance Y, grey = below the horizon")
    return save(fig, path)


def material_phi_slice(material, record, path) -> Path:
    """θh × φh slice at θd = 10°, φd = 90° of an anisotropic material: data | fit | difference
    (`brdffit.plots.plot_phi_slice`)."""
    from brdffit import plots

    fig = plots.plot_phi_slice(material, record)
    fig.set_size_inches(13.5, 4.3)
    fig.suptitle(f"{material.name}: θh × φh slice at θd = {plots.slices.PHI_SLICE_THETA_D:g}°, φd = 90° (φh = 0: "
                 f"along the tangent), best fit {record['model']} (Ngan E = {float(record['error']):.3g})\n"
                 "luminance Y, grey = below the horizon")
    return save(fig, path)


LOBE_THETA_I = (30.0, 60.0)
#: the plane azimuths of an anisotropic material's lobes: along its tangent and across it
LOBE_PLANES_ANISOTROPIC = (0.0, 90.0)


def lobe_planes(material) -> tuple[float, ...]:
    """The incidence-plane azimuths the report draws a material's lobes in: two for an anisotropic one."""
    return LOBE_PLANES_ANISOTROPIC if getattr(material, "anisotropic", False) else (0.0,)


def lobe_needs_log(material, theta_i=LOBE_THETA_I, ratio: float = 30.0, planes=(0.0,)) -> bool:
    """Whether the data's incidence-plane lobes span more than `ratio` (then a log axis shows them better)."""
    from brdffit import plots
    from brdffit.plots._fits import material_values

    lo, hi = np.inf, 0.0
    for ph in planes:
        for ti in theta_i:
            wi, wo = plots.incidence_plane(ti, np.linspace(-85.0, 85.0, 69), ph)
            v = plots.lobe_values(material_values(material, wi, wo), ti)
            v = v[np.isfinite(v) & (v > 0)]
            if v.size:
                lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
    return bool(hi > ratio * lo)


def material_lobes(material, records, path) -> tuple[Path, bool]:
    """Incidence-plane lobes at θi = 30°, 60° of the data and the best fits (`brdffit.plots.plot_lobe`), in the
    planes of `lobe_planes` (along and across the tangent for an anisotropic material), on a log axis when the
    data spans more than 30× (specular), else linear. Returns (path, log)."""
    from brdffit import plots

    planes = lobe_planes(material)
    log = lobe_needs_log(material, planes=planes)
    fig = plots.plot_lobe(material, records, theta_i=LOBE_THETA_I, log=log, planes=planes)
    fig.set_size_inches(11.5 * len(planes), 7.6)
    if not log:  # a linear polar radius gets many crowded tick labels at this size: keep three
        from matplotlib import ticker

        for ax in fig.axes:
            if ax.name == "polar":
                ax.yaxis.set_major_locator(ticker.MaxNLocator(3))
    return save(fig, path), log


def material_spheres(material, records, path, size: int, spp: int | None, lighting: str = "studio", cache=None):
    """Rendered spheres: the measured reference | each fit, with ΔE2000 maps (`brdffit.render.compare`). With
    `cache` (a `brdffit.report.cache.RenderCache`) each render is read from it if made before with the same
    inputs and code, else written to it. Returns (path, [mean ΔE2000 per fit])."""
    from brdffit.render import compare
    from brdffit.render.scene import from_measured, from_result

    def sphere(what: dict, surface):
        make = lambda: compare.render_sphere(surface(), lighting, size, spp)  # noqa: E731
        if cache is None:
            return make()
        return cache.get_or_make(make, what="sphere", surface=what, lighting=lighting, size=size, spp=spp,
                                 target=compare.TARGET_NOISE, max_spp=compare.SPHERE_MAX_SPP)

    ref = sphere({"data": data_identity(material), "tangent_angle": float(getattr(material, "tangent_angle", 0.0))},
                 lambda: from_measured(material))
    fits = []
    for rec in records:
        label = f"{rec['model']}\nNgan E {float(rec['error']):.3g}"
        fits.append((label, sphere({"model": rec["model"], "params": rec["params"]}, lambda rec=rec: from_result(rec))))
    row = compare.build_row(material.name, ref, fits)
    path = Path(path)
    compare.figure([row], path, lighting)  # full RGB: a 256-colour palette bands smooth converged shading
    return path, list(row.mean_delta_e)
