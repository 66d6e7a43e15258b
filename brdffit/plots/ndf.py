"""Microfacet distributions at matched roughness: D(θh), Smith masking G1, masking-shadowing G2 and the
lobes in polar form (`brdffit.terms.ndf`, `brdffit.terms.shadowing`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from brdffit.errors import BrdffitError
from brdffit.plots._style import new_figure, styled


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


@styled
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
    fig = new_figure((13.0, 10.0))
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
        Line2D([], [], color="0.3", ls=_STYLES[j % 4], label=f"α = {a:g}") for j, a in enumerate(rough)
    ]
    axp.legend(handles=handles, loc="lower left", bbox_to_anchor=(-0.05, 0.0), fontsize=9)
    fig.suptitle("Microfacet NDFs: Phong n = 2/α² − 2, Beckmann α, GGX α, GTR(α, γ)")
    return fig
