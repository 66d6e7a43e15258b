"""brdffit: fit and compare analytic BRDF models against measured reflectance, in JAX.

Conventions (docs/conventions.md): local shading frame with normal +z; `wi` points toward the light, `wo` toward
the viewer, both away from the surface; a BRDF returns f(wi, wo) in 1/sr, linear RGB, shape (..., 3), without
the cos θi factor, and 0 when either direction is below the horizon.

Importing brdffit changes no global state: fitting and metrics run in float64, which their entry points (and
the command line) switch on with `enable_x64()` (brdffit.precision).

The public API (also as `brdffit.get_model`, `brdffit.load_materials`, `brdffit.fit_material`, ...):

- `brdffit.models`: `get_model(name)`, `REGISTRY`, `Param`, `linear_model`, `register` (docs/models.md);
- `brdffit.data.load_materials(spec)`: MERL .binary, NBRDF .h5, directories, `synthetic:NAME` (docs/formats.md);
- `brdffit.fit`: `fit_material(material, model)`, `fit_materials`, `FitConfig` (docs/fitting.md);
- `brdffit.metrics.ngan_error`, `brdffit.measure.measurement_set` (docs/metric.md);
- `brdffit.report.build_report`, `brdffit.render`, `brdffit.plots`.
"""

from brdffit._version import __version__  # single source: brdffit/_version.py
from brdffit.precision import enable_x64, x64_enabled

#: The public API, imported on first use (PEP 562) so that `import brdffit` stays light.
_LAZY = {
    "get_model": "brdffit.models",
    "REGISTRY": "brdffit.models",
    "load_materials": "brdffit.data.sources",
    "FitConfig": "brdffit.fit",
    "fit_material": "brdffit.fit",
    "fit_materials": "brdffit.fit",
    "measurement_set": "brdffit.measure",
    "ngan_error": "brdffit.metrics",
    "low_e2": "brdffit.metrics",
    "build_report": "brdffit.report",
}

__all__ = ["__version__", "enable_x64", "x64_enabled", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'brdffit' has no attribute {name!r}")
