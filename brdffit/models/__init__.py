"""Every BRDF model by its registry name (docs/models.md).

Importing this package registers all models. `get_model(name)` returns one; `REGISTRY` maps names to models.
A model is defined, documented and registered in one module of this package (one module per model family);
the fitter, report, renderer and the registry-wide tests (tests/test_registry.py) need no other edit.
"""

from brdffit.models.base import KD, KS, LinearModel, Model, linear_model
from brdffit.models.param import Param
from brdffit.models.registry import (
    REGISTRY,
    UnknownModelError,
    fitted_models,
    get_model,
    register,
    register_family,
    unregister,
)
from brdffit.models.space import FitSpace

# the model families, registered on import (order = the order `brdffit models` lists them)
from brdffit.models import classic  # noqa: E402, F401, I001
from brdffit.models import microfacet  # noqa: E402, F401
from brdffit.models import he  # noqa: E402, F401
from brdffit.models import oren_nayar  # noqa: E402, F401
from brdffit.models import disney  # noqa: E402, F401
from brdffit.models import low  # noqa: E402, F401
from brdffit.models import renderer  # noqa: E402, F401
from brdffit.models import sgd  # noqa: E402, F401
from brdffit.models import student_t  # noqa: E402, F401
from brdffit.models import epd  # noqa: E402, F401
from brdffit.models import ward_gmd  # noqa: E402, F401
from brdffit.models import aniso  # noqa: E402, F401

__all__ = [
    "KD", "KS", "REGISTRY", "FitSpace", "LinearModel", "Model", "Param", "UnknownModelError",
    "fitted_models", "get_model", "linear_model", "register", "register_family", "unregister",
]
