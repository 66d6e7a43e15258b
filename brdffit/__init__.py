"""brdffit: fit and compare analytic BRDF models against measured reflectance, in JAX.

Conventions (DESIGN.md §3): local shading frame with normal +z; `wi` points toward the light, `wo` toward
the viewer, both away from the surface; a BRDF returns f(wi, wo) in 1/sr, linear RGB, shape (..., 3), without
the cos θi factor, and 0 when either direction is below the horizon. Fitting and metrics run in float64.
"""

import jax

jax.config.update("jax_enable_x64", True)

from brdffit._version import __version__  # noqa: E402, F401  (single source: brdffit/_version.py)
