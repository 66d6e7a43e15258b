"""θh × θd slices at fixed φd (Rusinkiewicz 1998 coordinates): data | model | model − data."""

from __future__ import annotations

import jax.numpy as jnp
import matplotlib
import numpy as np
from matplotlib import colors as mcolors
from matplotlib.figure import Figure

from brdffit.errors import BrdffitError
from brdffit.plots._fits import as_fit, eval_fit, material_name
from brdffit.plots._style import luminance, new_figure, styled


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
    model, params = as_fit(fit)
    _, _, wi, wo, ok = slice_directions(n)
    data = luminance(np.asarray(material.evaluate(jnp.asarray(wi), jnp.asarray(wo))), channel)
    mod = luminance(eval_fit(model, params, wi, wo), channel)
    data = np.where(ok & np.isfinite(data) & (data >= 0), data, np.nan)
    mod = np.where(ok, mod, np.nan)
    return data, mod, mod - data


@styled
def plot_slice(material, fit, n: int = 90, channel: str = "Y") -> Figure:
    """θh × θd image at φd = 90° (φh = 0): data | model | model − data, log colour scales.

    Data and model share one logarithmic colour scale (1/sr); the difference uses a symmetric log scale
    (linear within 1e-3 × the data's 99th percentile). Grey: below the horizon or no valid data.
    """
    model, params = as_fit(fit)
    data, mod, diff = slice_images(material, (model, params), n, channel)
    pos = np.concatenate([data[np.isfinite(data) & (data > 0)], mod[np.isfinite(mod) & (mod > 0)]])
    if pos.size == 0:
        raise BrdffitError(f"plot slice: {material_name(material)} has no positive values in the slice")
    vmax = float(np.max(pos))
    vmin = max(float(np.percentile(pos, 1)), vmax * 1e-6)
    dmax = float(np.nanmax(np.abs(diff))) if np.any(np.isfinite(diff)) else 1.0
    lin = max(vmax * 1e-3, dmax * 1e-4, 1e-12)
    qty = "f" if channel == "Y" else f"f ({channel})"
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="0.75")
    dcmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="0.75")

    fig = new_figure((15.5, 5.0))
    axes = fig.subplots(1, 3)
    ext = (0, 90, 90, 0)  # x: θd, y: θh (0 at the top, like the MERL layout)
    panels = [
        (data, f"data: {material_name(material)}", mcolors.LogNorm(vmin, vmax), cmap, f"{qty} (1/sr)"),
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
