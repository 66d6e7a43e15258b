"""The sphere grid: a measured reference and fitted models rendered on spheres under the same lighting, with
a CIE ΔE2000 heat map of each model against the reference.

Every sphere is rendered with the same camera, lighting, seed and sample count, so the Monte Carlo sample
directions are identical from one material to the next (common random numbers): the ΔE maps show the
difference of the BRDFs, not of the noise. All images share the reference's exposure (Reinhard et al.'s
log-average key, `image.auto_exposure`) and tone curve; ΔE2000 is computed on the CIE Lab values of the
sRGB display images (`image.delta_e_2000`), and its mean is taken over the pixels covered by the sphere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdffit.render import image
from brdffit.render.presets import sphere_camera, sphere_scene
from brdffit.render.progressive import TARGET_NOISE, render_converged
from brdffit.render.scene import Surface
from brdffit.render.trace import Renderer, Settings


@dataclass
class Row:
    """One material: the reference render and each model's, with display images and ΔE maps."""

    name: str
    reference: np.ndarray  # HDR (H, W, 3)
    models: list = field(default_factory=list)  # [(label, hdr)]
    exposure: float = 1.0
    display: list = field(default_factory=list)  # [reference, model...] sRGB display images
    delta_e: list = field(default_factory=list)  # [(H, W)] per model
    mean_delta_e: list = field(default_factory=list)


def sphere_mask(size: int) -> np.ndarray:
    """Pixels (centres) of the sphere-grid camera whose ray hits the unit sphere at the origin."""
    cam = sphere_camera()
    j, i = np.meshgrid(np.arange(size), np.arange(size))
    x = (j + 0.5) / size
    y = (i + 0.5) / size
    u, v, w = (np.asarray(a) for a in (cam.u, cam.v, cam.w))
    d = (
        -cam.focal * w
        + ((x - 0.5) * cam.height * cam.aspect)[..., None] * u
        + ((0.5 - y) * cam.height)[..., None] * v
    )
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    e = np.asarray(cam.eye)
    b = d @ e
    disc = b * b - (e @ e - 1.0)
    return disc > 0


#: the most samples per pixel a converged sphere takes: a narrow lobe mirroring the studio's soft boxes (a GTR or
#: two-lobe highlight) converges slowly, and would otherwise take minutes per sphere (docs/rendering.md)
SPHERE_MAX_SPP = 1024


def render_sphere(
    surface: Surface, lighting: str = "studio", size: int = 256, spp: int | None = None, lights_env=None,
    target: float = TARGET_NOISE, **settings
) -> np.ndarray:
    """HDR render (size, size, 3) of the unit sphere with `surface` under a lighting preset (or `lights_env` =
    (lights, environment), a user's map): converged to relative noise `target` over the sphere's pixels
    (`progressive.render_converged`, at most SPHERE_MAX_SPP samples), or exactly `spp` samples per pixel if
    given."""
    scene = sphere_scene(surface, lighting, lights_env=lights_env)
    r = Renderer(scene, sphere_camera(), size, size, Settings(**settings))
    if spp is not None:
        return r.render(spp)
    return render_converged(r, target, max_spp=SPHERE_MAX_SPP, mask=sphere_mask(size))[0]


def build_row(name, reference_hdr, models, curve: str = "aces", exposure: float | None = None) -> Row:
    """Tone-map a reference and its models with the reference's exposure and compute the ΔE maps."""
    mask = sphere_mask(reference_hdr.shape[0])
    if exposure is None:
        exposure = image.auto_exposure(reference_hdr, mask)
    row = Row(name, reference_hdr, list(models), exposure)
    ref_disp = image.to_display(reference_hdr, exposure, curve)
    row.display.append(ref_disp)
    for _, hdr in row.models:
        disp = image.to_display(hdr, exposure, curve)
        de = image.delta_e_2000(ref_disp, disp)
        row.display.append(disp)
        row.delta_e.append(de)
        row.mean_delta_e.append(float(de[mask].mean()))
    return row


#: the ΔE2000 colour range of every sphere figure (fixed, so figures compare): below ~1 a difference is not
#: perceptible (Sharma et al. 2005; the CIE's JND), 2–3 is noticeable side by side, ≥ 6 obvious at a glance —
#: the magma map is near black below 1, orange at 4, pale yellow from 8 on (docs/rendering.md)
DELTA_E_RANGE = 8.0


def figure(rows: list[Row], out, lighting: str = "", de_max: float | None = DELTA_E_RANGE) -> Path:
    """Write the grid as a PNG: per material, a row of spheres (reference, then the models) and below each
    model its ΔE2000 heat map with the mean ΔE in the caption (colour range 0–`de_max`, default the fixed
    DELTA_E_RANGE; None: the 99.5th percentile of the maps)."""
    import matplotlib.pyplot as plt

    ncol = 1 + max(len(r.models) for r in rows)
    size = rows[0].reference.shape[0]
    if de_max is None:
        de_max = max([float(np.percentile(d, 99.5)) for r in rows for d in r.delta_e] + [1.0])
        de_max = float(np.ceil(de_max))
    cell = 2.4
    # the colour bar and its label get a fixed strip of 1.2 in on the right, whatever the number of columns
    width = cell * ncol + 1.3
    fig, axes = plt.subplots(2 * len(rows), ncol, figsize=(width, cell * 2 * len(rows) + 0.5), squeeze=False)
    im = None
    for k, row in enumerate(rows):
        top, bottom = axes[2 * k], axes[2 * k + 1]
        top[0].imshow(row.display[0], interpolation="nearest")
        top[0].set_title(f"{row.name}\nmeasured reference", fontsize=9)
        bottom[0].text(
            0.5,
            0.5,
            "ΔE2000 vs\nreference\n(CIE 2000 on Lab\nof sRGB display)",
            ha="center",
            va="center",
            fontsize=9,
            transform=bottom[0].transAxes,
        )
        for c, ((label, _), disp, de, mde) in enumerate(
            zip(row.models, row.display[1:], row.delta_e, row.mean_delta_e, strict=True), start=1
        ):
            top[c].imshow(disp, interpolation="nearest")
            top[c].set_title(label, fontsize=9)
            im = bottom[c].imshow(de, cmap="magma", vmin=0.0, vmax=de_max, interpolation="nearest")
            bottom[c].set_xlabel(f"mean ΔE = {mde:.2f}", fontsize=10)
        for c in range(len(row.models) + 1, ncol):
            top[c].axis("off")
            bottom[c].axis("off")
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
        for s in ax.spines.values():
            s.set_visible(False)
    if im is not None:
        cax = fig.add_axes([1.0 - 1.0 / width, 0.15, 0.14 / width, 0.7])
        fig.colorbar(im, cax=cax, label="ΔE2000 (≈1: just noticeable)", extend="max")
    fig.text(0.01, 0.005, f"{size}×{size} px per sphere, lighting: {lighting}", fontsize=8, va="bottom")
    fig.subplots_adjust(left=0.02, right=1.0 - 1.2 / width, top=0.9, bottom=0.08, wspace=0.05, hspace=0.3)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=max(100, int(size / cell)))
    plt.close(fig)
    return out


def hdr_mosaic(rows: list[Row]) -> np.ndarray:
    """All HDR sphere renders side by side (one row of spheres per material), (R·H, C·W, 3) float32."""
    ncol = 1 + max(len(r.models) for r in rows)
    h, w, _ = rows[0].reference.shape
    out = np.zeros((len(rows) * h, ncol * w, 3), np.float32)
    for k, row in enumerate(rows):
        for c, hdr in enumerate([row.reference] + [m[1] for m in row.models]):
            out[k * h : (k + 1) * h, c * w : (c + 1) * w] = hdr
    return out
