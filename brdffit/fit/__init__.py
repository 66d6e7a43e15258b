"""Fitting: parameters of a registered model that minimise the Ngan error (or Löw's E2) for a batch of materials.

`fit_material(s)` is the entry point; `FitConfig` holds the knobs. The engine (`engine`) drives a projected
Levenberg–Marquardt solver over the model's fit space with the albedos solved by variable projection
(`varpro`). See docs/fitting.md.
"""

from brdffit.fit.engine import (  # noqa: F401
    FitConfig,
    FitResult,
    albedo_names,
    config_sets,
    fit_arrays,
    fit_material,
    fit_materials,
    fit_sampled,
    named_params,
    pair_config,
    projection,
    sample_materials,
    start_grid,
)
from brdffit.fit.space import fit_space  # noqa: F401
