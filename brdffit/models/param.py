"""A model parameter: name, bounds, default, RGB or scalar, meaning (docs/models.md, "Parameters")."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Param:
    """One named parameter: bounds [lower, upper], a default, RGB (shape (3,)) or scalar, and what it means."""

    name: str
    lower: float
    upper: float
    default: float
    rgb: bool = False
    doc: str = ""

    @property
    def shape(self) -> tuple[int, ...]:
        return (3,) if self.rgb else ()
