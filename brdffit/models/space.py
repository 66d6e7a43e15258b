"""How the fitter sees a model: its fit coordinates, the map to the model's shape params, a canonical form of
equivalent parameter sets, and the start strategy (docs/fitting.md, "Fit spaces").

A model that needs none of this (most) has no `space`; the fitter then iterates on its shape params directly
(`default_space`). A model with a reparametrisation (Lafortune's scale-free (Cxy, Cz)), a symmetry (two
identical lobes) or a hard cost landscape (He's series regime) declares a `FitSpace` where it is defined, so
that the fitter, the report and the renderer never mention a model by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from brdffit.models.param import Param


def _same(values: dict) -> dict:
    return dict(values)


@dataclass(frozen=True)
class FitSpace:
    """The fit coordinates of a model: a linear-in-albedo model's shape params (its albedos are solved by
    variable projection), or every param of a plain model fitted directly (`brdffit.fit.direct`).

    - `params`: the iterated parameters; an RGB `Param` is three coordinates (one per channel).
    - `to_shape(values)`: the model's shape params from a dict of coordinate values (identity by default).
    - `canonical(params)`: one representative of a set of equivalent full parameter dicts (plain numbers), e.g.
      the sharper of two identical lobes first; applied to every reported fit.
    - `determines`: pairs (coordinate, model params it sets) for coordinates that are not model params, so a
      coordinate stopped at its bound is reported in the model's own terms.
    - `unreachable(params)`: reasons why a given (e.g. published) shape-parameter set is outside what this
      space can represent; by default the bounds of the model's shape params are checked.
    - `identifiable`: (coordinate, lo, hi) ranges in which the standard measurement set determines the
      coordinate (e.g. a lobe must be wider than the MERL θh bins); the recovery tests draw their truths there
      and check that the fit returns them. A coordinate not listed is drawn from the middle half of its box
      axis; when some are listed, the unlisted ones are taken as not determined by the data (e.g. a conductor's
      η, k beside a free RGB reflectance) and only the fit's error is checked for them.
    - `jointly_determined`: identifiable coordinates that the data determine only together, as one curve (SGD's
      fitted G1 = 1 + Λ(1 − exp(c (θ − θ0)^k)): its four params trade off along a valley where the error changes
      by < 1e-6 of the data's RMS for 0.3% changes); the recovery tests draw them from their ranges and check the
      fit's error, not their values.
    - `degenerate`: why the data leave the coordinates nearly undetermined (a valley of near-equal costs), or
      "" when they are determined; the recovery tests then ask the fit for a small error, not a zero one.
    - `grid_points`, `n_starts`, `grid_bins`: the start strategy (about `grid_points` grid starts, LM from the
      best `n_starts` of them, the grid scored on every `grid_bins`-th bin of the coarse set).
    - `grid_params`: the fit params the start grid spans (default: all); the others start at their `Param`
      default. For a model with many shape params whose few leading ones set the lobe (Bagher's SGD: α, p, F0;
      its fitted G1 and F1 start at a mild correction), a product grid over all of them would be thousands of
      starts. `start_values` (name, value) sets where such a param starts (default: its `Param` default).
    - `separable`: every shape param is RGB and channel c of the lobe depends only on channel c of each, so the
      Ngan error is a sum of three independent one-channel problems; the fitter solves them apart (three fits
      of one channel's coordinates instead of one of all three channels': a third of the tangents per bin and
      a block-diagonal problem, `brdffit.fit.engine`).
    - `restart_at_upper`: (param, params) — where the polished fit ends with `param` at its upper bound, the
      polish is run once more from that point with `params` set to their start values, and the lower cost is
      kept (docs/fitting.md, "Separable channels"). SGD: θ0 = π/2 switches its fitted G1 off, a basin whose four
      G1 params have no gradient; restarting from the mild correction lowered 25 of 64 such NBRDF channel fits.
    """

    params: tuple[Param, ...]
    to_shape: Callable[[dict], dict] = _same
    canonical: Callable[[dict], dict] = _same
    determines: tuple[tuple[str, tuple[str, ...]], ...] = ()
    unreachable: Callable[[dict], list[str]] | None = None
    identifiable: tuple[tuple[str, float, float], ...] = ()
    jointly_determined: tuple[str, ...] = ()
    degenerate: str = ""
    grid_points: int = 48
    n_starts: int = 3
    grid_bins: int = 1
    grid_params: tuple[str, ...] = ()
    start_values: tuple[tuple[str, float], ...] = ()
    separable: bool = False
    restart_at_upper: tuple[str, tuple[str, ...]] | tuple = ()

    def model_params_of(self, coordinate: str) -> tuple[str, ...]:
        """The model params a fit coordinate sets (itself when it is one)."""
        return dict(self.determines).get(coordinate, (coordinate,))


def outside_bounds(params: tuple[Param, ...], values: dict) -> list[str]:
    """'name = v outside [lo, hi]' for every scalar or RGB value of `params` in `values` beyond its bounds."""
    out = []
    for p in params:
        if p.name not in values:
            continue
        v = values[p.name]
        for x in v if isinstance(v, list | tuple) else [v]:
            if not p.lower <= float(x) <= p.upper:
                out.append(f"{p.name} = {float(x):.3g} outside the bounds [{p.lower:g}, {p.upper:g}]")
                break
    return out
