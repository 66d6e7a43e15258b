"""Direct least squares for a model with no linear albedo: every parameter is a box coordinate.

A plain `Model` that declares a `FitSpace` (e.g. the glTF 2.0 metallic-roughness BRDF, where base colour enters
through Schlick's F90 and the (1 − max F) diffuse weight, so no parameter is linear) is fitted on the explicit
residual r = s ⊙ (f(u) − d), with s² the same weights as the projected problem (`brdffit.fit.varpro.target`,
docs/metric.md). The Levenberg–Marquardt solver (`brdffit.fit.solver`) needs only ‖r‖², JᵀJ and Jᵀr; they
are one set of weighted moments of the p forward-mode tangents ∂f/∂u_i and the residual f − d per channel,
formed in one fused pass over the bins (as in `varpro`, without the albedo solve), and handed to the solver
as the same (p + 1)-long compressed residual (`varpro.compressed_residual`: J̃ᵀJ̃ = JᵀJ, J̃ᵀr̃ = Jᵀr, ‖r̃‖² = ‖r‖²).

`DirectProblem` has the interface of `varpro.Projection` (`shape`, `cost`, `compressed_residual`, `albedos`,
`values`), with no albedos, so the engine drives both alike.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from brdffit.fit.varpro import Target, compressed_residual, outer_sum
from brdffit.models import Model


class DirectProblem:
    """`model` (a plain `Model` with a `FitSpace` over all its params) with params mapped from box
    coordinates u (`shape(u)` → the full param dict). Methods take u (p,) and a `Target`; pure, traceable."""

    def __init__(self, model: Model, shape, p: int):
        self.model = model
        self.shape = shape
        self.p = p

    def values(self, params, albedo, wi, wo):
        """Model values at wi, wo (N, 3); `albedo` (0, 3) is unused (the interface of `Projection.values`)."""
        del albedo
        return self.model.eval(params, wi, wo)

    def _residual_columns(self, u, tg: Target):
        """f(u) − d (3, N) (the data's invalid bins carry zero weight in s²)."""
        return self.model.eval(self.shape(u), tg.wi, tg.wo).T - tg.data

    def cost(self, u, tg: Target):
        """‖r‖² = Σ s² (f − d)² (relative: the data's Σ s² d² = 1)."""
        return jnp.sum(tg.s2 * self._residual_columns(u, tg) ** 2)

    def albedos(self, u, tg: Target):
        """No linear albedos: a (3, 0) array."""
        del tg
        return jnp.zeros((3, 0), u.dtype)

    def normal_equations(self, u, tg: Target):
        """(‖r‖², JᵀJ (p, p), Jᵀr (p,)) from the moments of [∂f/∂u_1 … ∂f/∂u_p, f − d] per channel."""
        eye = jnp.eye(self.p, dtype=u.dtype)
        res = lambda uu: self._residual_columns(uu, tg)  # noqa: E731
        pairs = [jax.jvp(res, (u,), (eye[i],)) for i in range(self.p)]  # p plain JVPs (see varpro._columns)
        r = pairs[0][0] if pairs else res(u)
        mom = jnp.sum(outer_sum(tg.s2, [t for _, t in pairs] + [r]), axis=0)  # (p + 1, p + 1), summed over c
        p = self.p
        return mom[p, p], 0.5 * (mom[:p, :p] + mom[:p, :p].T), mom[:p, p]

    def compressed_residual(self):
        """fn(u, tg) → r̃ (p + 1,) with forward-mode Jacobian [R; 0] (`varpro.compressed_residual`)."""
        return compressed_residual(self.normal_equations)
