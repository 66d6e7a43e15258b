"""Oren-Nayar rough diffuse reflection: the qualitative model (Oren & Nayar 1994, 'Generalization of Lambert's
reflectance model', SIGGRAPH, Eq. 30) — registry name `oren-nayar`.

    f = kd/π · (A + B · max(0, cos(φi − φo)) · sin α · tan β),   α = max(θi, θo), β = min(θi, θo),
    A = 1 − 0.5 σ²/(σ² + 0.33),   B = 0.45 σ²/(σ² + 0.09),

σ the standard deviation (radians) of the Gaussian distribution of V-cavity facet slopes. This is the simplified
"qualitative" model (the A, B form), not the full model with the C1, C2, C3 terms and the interreflection
component. Evaluated without angles or divisions by sin θ: max(0, cos Δφ) sin α tan β = max(0, wi_xy·wo_xy) /
max(cos θi, cos θo).

σ = 0 is Lambert. reciprocal=True (symmetric in wi, wo). Not energy conserving: as θi → 90° the albedo tends to
A + B/2, which exceeds 1 for σ < 0.326 (1.015 at σ = 0.2), although at normal incidence it is A ≤ 1.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from brdffit.models.base import Model
from brdffit.models.param import Param
from brdffit.models.registry import register


def oren_nayar_ab(sigma):
    """(A, B) of the qualitative model (Oren & Nayar 1994, Eq. 30)."""
    s2 = sigma * sigma
    return 1.0 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)


def oren_nayar_factor(sigma, wi, wo):
    """A + B max(0, cos(φi − φo)) sin α tan β (per unit kd/π), shape (...), 0 below the horizon."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    a, b = oren_nayar_ab(sigma)
    xy = wi[..., 0] * wo[..., 0] + wi[..., 1] * wo[..., 1]
    cmax = jnp.where(m, jnp.maximum(ci, co), 1.0)
    return jnp.where(m, a + b * jnp.maximum(0.0, xy) / cmax, 0.0)


def eval_oren_nayar(p, wi, wo):
    return p["kd"] / jnp.pi * oren_nayar_factor(p["sigma"], wi, wo)[..., None]


OREN_NAYAR = register(
    Model(
        name="oren-nayar",
        params=(
            Param("kd", 0.0, 1.0, 0.5, rgb=True, doc="diffuse albedo ρ"),
            Param("sigma", 0.0, math.pi / 2, 0.3, doc="facet slope standard deviation σ (radians)"),
        ),
        eval_fn=eval_oren_nayar,
        summary="Oren-Nayar 1994 qualitative model (Eq. 30): kd/π (A + B max(0, cos Δφ) sin α tan β).",
        reciprocal=True,
        energy_conserving=False,
        fitted=False,
        tags=("diffuse",),
    )
)
