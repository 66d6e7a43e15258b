"""How the report writes numbers: missing values as NaN in the statistics and as "–" in the text."""

from __future__ import annotations

import numpy as np


def as_float(x) -> float:
    return float("nan") if x is None else float(x)


def fmt(x, digits: int = 4) -> str:
    if x is None or not np.isfinite(x):
        return "–"
    return f"{x:.{digits}g}"


def pct(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{100 * x:.1f}%"
