"""The model registry: every model by its registry name (docs/models.md).

`register(model)` adds a model; `register_family(prefix, build)` adds a family whose members are built on
first request from their name (e.g. `microfacet:NDF:G:F`), so this module imports no model module.
"""

from __future__ import annotations

from collections.abc import Callable

from brdffit.errors import BrdffitError
from brdffit.models.base import Model

REGISTRY: dict[str, Model] = {}
_FAMILIES: dict[str, Callable[[str], Model]] = {}


class UnknownModelError(BrdffitError, KeyError):
    """Raised for a model name that is not in the registry; the message lists the valid names."""

    def __str__(self):  # KeyError quotes its message; keep it readable
        return str(self.args[0])


def register(model: Model) -> Model:
    if model.name in REGISTRY:
        raise ValueError(f"model {model.name!r} registered twice")
    REGISTRY[model.name] = model
    return model


def unregister(name: str) -> None:
    """Remove a model (for tests that register a throwaway model)."""
    REGISTRY.pop(name, None)


def register_family(prefix: str, build: Callable[[str], Model]) -> None:
    """Names 'PREFIX:...' are built by `build(name)` (which registers and returns the model) on first request."""
    _FAMILIES[prefix] = build


def get_model(name: str) -> Model:
    """The registered model `name`; a family member ('microfacet:NDF:G:F') is built and registered on first use."""
    if name not in REGISTRY:
        family = _FAMILIES.get(name.split(":", 1)[0]) if ":" in name else None
        if family is not None:
            return family(name)
    try:
        return REGISTRY[name]
    except KeyError:
        raise UnknownModelError(f"unknown model {name!r}; valid models: {', '.join(sorted(REGISTRY))}") from None


def fitted_models() -> list[str]:
    """The Ngan et al. 2005 fitted set, in registry order."""
    return [n for n, m in REGISTRY.items() if m.fitted]
