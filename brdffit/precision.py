"""Float64 for the numerics that need it, without global state at import (docs/conventions.md, "Precision").

`import brdffit` leaves JAX's configuration alone. The fitter, the metrics and the report need float64
(Ngan errors of good fits are ~1e-2 of moments that are summed over ~10⁶ bins); their entry points call
`enable_x64()`, and so does the command line. Lower-level functions that are handed arrays call
`require_x64()`, which raises a clear error instead of silently computing in float32.
"""

from __future__ import annotations

import jax

from brdffit.errors import BrdffitError


class PrecisionError(BrdffitError):
    """Float64 is required and JAX has it switched off."""


def x64_enabled() -> bool:
    return bool(jax.config.jax_enable_x64)


def enable_x64() -> None:
    """Switch JAX to float64 (`jax_enable_x64`); a no-op when it is on already."""
    if not x64_enabled():
        jax.config.update("jax_enable_x64", True)


def require_x64(what: str) -> None:
    """Raise PrecisionError naming `what` when float64 is off."""
    if not x64_enabled():
        raise PrecisionError(
            f"{what} needs float64, and JAX has it off: call brdffit.enable_x64() (or set JAX_ENABLE_X64=1) "
            "before creating any arrays"
        )
