"""`brdffit models`: the registry as a table (name, kind, parameters with bounds, summary)."""

from __future__ import annotations

import math

from brdffit.models import REGISTRY, LinearModel


def _bound(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:g}"


def models_table() -> str:
    rows = []
    for name, m in REGISTRY.items():
        kind = "fitted" if m.fitted else ("linear" if isinstance(m, LinearModel) else "eval")
        params = ", ".join(
            f"{p.name}{'[rgb]' if p.rgb else ''} ∈ [{_bound(p.lower)}, {_bound(p.upper)}]" for p in m.params
        )
        rows.append((name, kind, params, m.summary))
    w0 = max(len(r[0]) for r in rows)
    lines = [f"{'model':<{w0}}  {'kind':<6}  parameters", f"{'-' * w0}  {'-' * 6}  {'-' * 10}"]
    for name, kind, params, summary in rows:
        lines.append(f"{name:<{w0}}  {kind:<6}  {params}")
        if summary:
            lines.append(f"{'':<{w0}}  {'':<6}  {summary}")
    lines.append("")
    lines.append(
        "kinds: fitted = DESIGN §4 fitted set (kd/π + ks·lobe); linear = fittable, outside that set;"
    )
    lines.append(
        "       eval = evaluated, plotted and rendered. 'microfacet:NDF:G:F' names any microfacet combination."
    )
    return "\n".join(lines)


def add_arguments(parser) -> None:
    pass


def run(args) -> int:
    print(models_table())
    return 0
