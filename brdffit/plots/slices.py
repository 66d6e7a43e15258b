"""Slices in Rusinkiewicz 1998 coordinates, data | model | model − data: θh × θd at φh = 0 and fixed φd (the
isotropic slice), and θh × φh at fixed θd, φd (the φh slice of an anisotropic material: an isotropic BRDF is
constant along φh, a brushed one's highlight narrows and widens with it)."""

from __future__ import annotations

import jax.numpy as jnp
import matplotlib
import numpy as np
from matplotlib import colors as mcolors
from matplotlib.figure import Figure

from brdffit.errors import BrdffitError
from brdffit.plots._fits import as_fit, eval_fit, material_name, material_values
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
    _, _, wi, wo, ok = slice_directions(n)
    return _images(material, fit, wi, wo, ok, channel)


def _images(material, fit, wi, wo, ok, channel):
    model, params = as_fit(fit)
    data = luminance(material_values(material, wi, wo), channel)
    mod = luminance(eval_fit(model, params, wi, wo), channel)
    data = np.where(ok & np.isfinite(data) & (data >= 0), data, np.nan)
    mod = np.where(ok, mod, np.nan)
    return data, mod, mod - data


PHI_SLICE_THETA_D, PHI_SLICE_PHI_D = 10.0, 90.0  # near the mirror configuration, where D(h) shapes the lobe


def phi_slice_directions(n: int = 90, theta_d_deg: float = PHI_SLICE_THETA_D, phi_d_deg: float = PHI_SLICE_PHI_D):
    """Grid of n θh × n φh cells at fixed θd, φd: θh at the MERL squared spacing (cell i centred at
    ((i + ½)/n)² · 90°, fine near the specular peak), φh uniform over [0°, 180°) (every model here is invariant
    under φh → φh + 180°); rows are φh, columns θh. Returns (θh°, φh°, wi, wo, above)."""
    from brdffit.geometry import half_diff_to_io

    th = ((np.arange(n) + 0.5) / n) ** 2 * 90.0
    ph = (np.arange(n) + 0.5) / n * 180.0
    p, t = np.meshgrid(np.radians(ph), np.radians(th), indexing="ij")
    td, pd = np.full_like(t, np.radians(theta_d_deg)), np.full_like(t, np.radians(phi_d_deg))
    wi, wo = half_diff_to_io(jnp.asarray(t), jnp.asarray(p), jnp.asarray(td), jnp.asarray(pd))
    wi, wo = np.asarray(wi), np.asarray(wo)
    return th, ph, wi, wo, (wi[..., 2] > 0) & (wo[..., 2] > 0)


def phi_slice_images(material, fit, n: int = 90, channel: str = "Y", theta_d_deg: float = PHI_SLICE_THETA_D):
    """(data, model, model − data) images (n × n, rows φh, columns θh) of `phi_slice_directions`, in the
    material's tangent frame (φh = 0 along its tangent); NaN below the horizon and where the data is invalid."""
    _, _, wi, wo, ok = phi_slice_directions(n, theta_d_deg)
    return _images(material, fit, wi, wo, ok, channel)


def _triptych(fig, material, model_name, images, extent, xlabel, ylabel, xticks, yticks, channel):
    """The three panels: data and model on one logarithmic colour scale (1/sr), the difference on a symmetric
    log scale (linear within 1e-3 × the peak); grey below the horizon or where there is no valid data."""
    data, mod, diff = images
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
    axes = fig.subplots(1, 3)
    panels = [
        (data, f"data: {material_name(material)}", mcolors.LogNorm(vmin, vmax), cmap, f"{qty} (1/sr)"),
        (mod, f"model: {model_name}", mcolors.LogNorm(vmin, vmax), cmap, f"{qty} (1/sr)"),
        (diff, "model − data", mcolors.SymLogNorm(lin, vmin=-dmax, vmax=dmax), dcmap, "model − data (1/sr)"),
    ]
    for ax, (img, title, norm, cm, cb) in zip(axes, panels, strict=True):
        im = ax.imshow(
            np.ma.masked_invalid(img),
            extent=extent,
            origin="upper",
            norm=norm,
            cmap=cm,
            aspect="auto",
            interpolation="nearest",
            gid=title.split(":")[0],
        )
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_xticks(*xticks)
        ax.set_yticks(*yticks)
        ax.set_title(title)
        fig.colorbar(im, ax=ax, shrink=0.9, label=cb)
    return axes


@styled
def plot_slice(material, fit, n: int = 90, channel: str = "Y") -> Figure:
    """θh × θd image at φd = 90° (φh = 0): data | model | model − data, log colour scales (`_triptych`)."""
    model, _ = as_fit(fit)
    images = slice_images(material, fit, n, channel)
    fig = new_figure((15.5, 5.0))
    ticks = (np.arange(0, 91, 15),)
    axes = _triptych(fig, material, model.name, images, (0, 90, 90, 0), "θd (degrees)", "θh (degrees)", ticks, ticks,
                     channel)  # x: θd, y: θh (0 at the top, like the MERL layout)
    for ax in axes:
        ax.set_aspect("equal")
    fig.suptitle(f"θh × θd slice at φd = 90° ({'luminance Y' if channel == 'Y' else channel})")
    return fig


@styled
def plot_phi_slice(material, fit, n: int = 90, channel: str = "Y", theta_d_deg: float = PHI_SLICE_THETA_D) -> Figure:
    """θh × φh image at θd = `theta_d_deg`, φd = 90° (`phi_slice_directions`): data | model | model − data, log
    colour scales (`_triptych`). The θh axis is in the MERL squared spacing (the x position is √(θh/90°)), so a
    narrow specular peak spans many columns; rows are φh from 0° (along the tangent) at the top to 180°."""
    model, _ = as_fit(fit)
    images = phi_slice_images(material, fit, n, channel, theta_d_deg)
    fig = new_figure((15.5, 5.0))
    deg = np.array([0.0, 1.0, 5.0, 15.0, 40.0, 90.0])
    xticks = (np.sqrt(deg / 90.0), [f"{d:g}" for d in deg])
    yticks = (np.arange(0, 181, 45),)
    _triptych(fig, material, model.name, images, (0, 1, 180, 0), "θh (degrees; squared spacing)", "φh (degrees)",
              xticks, yticks, channel)
    fig.suptitle(f"θh × φh slice at θd = {theta_d_deg:g}°, φd = {PHI_SLICE_PHI_D:g}° "
                 f"({'luminance Y' if channel == 'Y' else channel}; φh = 0: along the tangent)")
    return fig
