"""Model registry: every BRDF model by its registry name (DESIGN.md §4).

Importing this package registers all models. `get_model(name)` returns one; `REGISTRY` maps names to models.
"""

from brdffit.models.base import (  # noqa: F401
    KD,
    KS,
    REGISTRY,
    LinearModel,
    Model,
    Param,
    UnknownModelError,
    fitted_models,
    get_model,
    linear_model,
    register,
)

# the model families, registered on import (order = the order `brdffit models` lists them)
from brdffit.models import classic  # noqa: E402, F401
from brdffit.models import microfacet  # noqa: E402, F401
from brdffit.models import he  # noqa: E402, F401
from brdffit.models import oren_nayar  # noqa: E402, F401
from brdffit.models import disney  # noqa: E402, F401
from brdffit.models import sgd  # noqa: E402, F401
from brdffit.models import student_t  # noqa: E402, F401
from brdffit.models import epd  # noqa: E402, F401
from brdffit.models import ward_gmd  # noqa: E402, F401
