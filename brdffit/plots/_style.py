"""Shared by every figure of `brdffit.plots`: the text style, figure creation (the object API, no pyplot
state, no backend chosen), saving, and luminance.

Scalar curves of RGB quantities show the luminance Y of linear sRGB, Y = 0.2126 R + 0.7152 G + 0.0722 B
(IEC 61966-2-1, the middle row of its RGB → XYZ matrix), unless a channel is asked for.
"""

from __future__ import annotations

import functools

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from brdffit.errors import BrdffitError

DPI = 130
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # IEC 61966-2-1 sRGB: Y of linear R, G, B
CHANNELS = {
    "Y": LUMINANCE,
    "r": np.array([1.0, 0, 0]),
    "g": np.array([0, 1.0, 0]),
    "b": np.array([0, 0, 1.0]),
}
MODEL_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")
#: Text sizes of every `brdffit.plots` figure, applied while it is built (`styled`), not to the process.
STYLE = {"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 9}


def styled(plot):
    """Decorator: build the figure under `STYLE` (matplotlib.rc_context), leaving the caller's rcParams as
    they were."""

    @functools.wraps(plot)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return plot(*args, **kwargs)

    return wrapper


def new_figure(figsize, **kwargs) -> Figure:
    """A figure at `DPI` with constrained layout, not registered with pyplot (no backend needed; it is
    garbage-collected like any object)."""
    return Figure(figsize=figsize, dpi=DPI, layout="constrained", **kwargs)


def save(fig: Figure, path) -> None:
    """Write a figure as PNG at its own dpi (≥ 120)."""
    fig.savefig(path, dpi=max(fig.dpi, 120))


def luminance(rgb, channel: str = "Y"):
    """(..., 3) linear RGB -> (...) luminance Y (or one channel: 'r', 'g', 'b')."""
    try:
        w = CHANNELS[channel]
    except KeyError:
        raise BrdffitError(f"unknown channel {channel!r}; use one of {', '.join(CHANNELS)}") from None
    return np.asarray(rgb, dtype=np.float64) @ w
