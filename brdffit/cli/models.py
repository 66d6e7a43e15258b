"""`brdffit models`: the registry as a table (name, kind, parameters with bounds, summary), or as JSON
(`--json`: one object per model; docs/models.md has every model's equations and references)."""

from __future__ import annotations

import inspect
import json
import math

from brdffit.models import REGISTRY, LinearModel


def _bound(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:g}"


def models_table() -> str:
    rows = []
    for name, m in REGISTRY.items():
        kind = _kind(m)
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
        "kinds: fitted = the fitted set of docs/models.md (kd/π + ks·lobe); linear = fittable (albedos by variable"
    )
    lines.append(
        "       projection), outside that set; direct = fittable, every param iterated (docs/fitting.md); eval ="
    )
    lines.append("       evaluated, plotted and rendered. 'microfacet:NDF:G:F' names any microfacet combination.")
    return "\n".join(lines)


def _kind(m) -> str:
    if m.fitted:
        return "fitted"
    if isinstance(m, LinearModel):
        return "linear"
    return "direct" if m.fittable else "eval"


def _number(x: float):
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")  # JSON has no inf


def _reference(m) -> str:
    """The first paragraph of the docstring of the model's lobe (or eval) function: it cites the paper and
    equation the formula comes from."""
    for fn in (getattr(m, "lobe_fn", None), m.eval_fn):
        doc = inspect.getdoc(fn) if fn is not None else None
        if doc:
            return " ".join(doc.split("\n\n")[0].split())
    return m.summary


def models_json() -> list[dict]:
    """Every registered model: name, kind, parameters (bounds, default, rgb, doc), summary, reference, flags."""
    out = []
    for name, m in REGISTRY.items():
        out.append(
            {
                "name": name,
                "kind": _kind(m),
                "parameters": [
                    {
                        "name": p.name,
                        "lower": _number(p.lower),
                        "upper": _number(p.upper),
                        "default": _number(p.default),
                        "rgb": p.rgb,
                        "doc": p.doc,
                    }
                    for p in m.params
                ],
                "summary": m.summary,
                "reference": _reference(m),
                "flags": {
                    "fitted": m.fitted,
                    "linear": isinstance(m, LinearModel),
                    "fittable": m.fittable,
                    "reciprocal": m.reciprocal,
                    "energy_conserving": m.energy_conserving,
                    "tags": list(m.tags),
                },
                "docs": "docs/models.md",
            }
        )
    return out


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print the registry as JSON (a list of objects)")


def run(args) -> int:
    if getattr(args, "json", False):
        print(json.dumps(models_json(), indent=1, ensure_ascii=False))
    else:
        print(models_table())
    return 0
