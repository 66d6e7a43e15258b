"""Holzschuch & Pacanowski 2017: the exponential power distribution (EPD) microfacet model, `epd`.

N. Holzschuch, R. Pacanowski, "A two-scale microfacet reflectance model combining reflection and
diffraction", ACM Transactions on Graphics 36(4), 2017, https://doi.org/10.1145/3072959.3073621 — its one-scale
(reflection only) microfacet model in the form of the BSDF benchmark (bsdfbenchmark/bbm)
include/bsdfmodel/holzschuchpacanowski.h (`epd`): include/ndf/epd.h (D, Eqs. 34–35),
include/maskingshadowing/vanginneken.h (G), include/bbm/fresnel_complex.h (conductor Fresnel, Shirley 1985
Eqs. 2.4–2.7), include/bsdfmodel/microfacet.h (Walter normalisation 4). See docs/models.md.

    f = kd/π + ks D_EPD(h) G(wi, wo) F(η + ik, h·wi) / (4 cos θi cos θo)

    D_EPD = p/(π Γ(1/p) β²) exp(−(tan²θh/β²)^p) / cos⁴θh                       (`brdffit.terms.ndf_after_ngan.d_epd`)
    G     = 1 / (1 + max(Λi, Λo) + λ(φ) min(Λi, Λo)),  λ(φ) = 4.41 φ/(4.41 φ + 1)
            (van Ginneken et al. 1998; Heitz 2014, Eq. 101), φ ∈ [0, π] the azimuth between wi and wo,
            Λ the Smith Λ of D_EPD (`brdffit.terms.ndf_after_ngan.lambda_epd`)
    F     = the exact conductor reflectance for η + ik (Shirley 1985 Eqs. 2.4–2.7, `complex_fresnel`; the
            same formulas as `brdffit.terms.fresnel.conductor`, with the square roots guarded)

Differences from BBM: BBM interpolates a table of G1 from the paper; we use the exact Smith Λ, computed by
quadrature and, for scalar params, interpolated from a table built for them to 3e-11 in ln(1 + Λ)
(docs/models.md, "Tabulated Λ"). BBM takes φ = |φi − φo| without wrapping it into [0, π], so the same pair of
directions gets a different λ depending on where the azimuths are measured from; we use the azimuth
difference in [0, π] as van Ginneken and Heitz define it. BBM's `epd` model has no albedo (its Eq. 25 is
omitted); we scale the lobe by the RGB albedo `ks`, as every fitted lobe here. G ≤ G1(wi) bounds the albedo by
1 (F ≤ 1, ks ≤ 1): `energy_conserving` (white furnace tested). No published fits of this model exist.
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.geometry import dot, half_vector
from brdffit.models.base import linear_model, roughness_of
from brdffit.models.param import Param
from brdffit.models.registry import register
from brdffit.models.space import FitSpace
from brdffit.terms import ndf_after_ngan as nd

BETA = Param("beta", 0.001, 1.0, 0.1, doc="EPD roughness β")
P = Param("p", 0.1, 5.0, 1.0, doc="EPD kurtosis p (1: Beckmann)")
ETA = Param("eta", 0.01, 10.0, 1.5, doc="real part of the complex index η + ik")
K = Param("k", 0.0, 20.0, 0.0, doc="imaginary part (extinction) of the complex index")


def van_ginneken_lambda(wi, wo):
    """λ(φ) = 4.41 φ / (4.41 φ + 1), φ ∈ [0, π] the azimuth difference of wi and wo (van Ginneken, Stavridi,
    Koenderink 1998; Heitz 2014, Eq. 101). 0 where either direction is along the normal."""
    num = wi[..., 0] * wo[..., 1] - wi[..., 1] * wo[..., 0]
    den = wi[..., 0] * wo[..., 0] + wi[..., 1] * wo[..., 1]
    ok = (jnp.abs(num) + jnp.abs(den)) > 0
    phi = jnp.where(ok, jnp.arctan2(jnp.abs(jnp.where(ok, num, 0.0)), jnp.where(ok, den, 1.0)), 0.0)
    return 4.41 * phi / (4.41 * phi + 1.0)


def g_van_ginneken(lam_i, lam_o, lam_phi):
    """Heitz 2014, Eq. 101: G2 = 1 / (1 + max(Λi, Λo) + λ min(Λi, Λo)) (0 where a Λ is +inf)."""
    return 1.0 / (1.0 + jnp.maximum(lam_i, lam_o) + lam_phi * jnp.minimum(lam_i, lam_o))


def complex_fresnel(x, eta, k):
    """Shirley 1985 ("Physically based lighting calculations for computer graphics", Eqs. 2.4–2.7; BBM
    include/bbm/fresnel_complex.h): with t = η² − k² − sin²θ, a² + b² = √(t² + 4η²k²), a = √((a² + b² + t)/2),
    R_s = (a² + b² − 2a cosθ + cos²θ)/(a² + b² + 2a cosθ + cos²θ),
    R_p = R_s (cos²θ (a² + b²) − (2a cosθ − sin²θ) sin²θ)/(cos²θ (a² + b²) + (2a cosθ + sin²θ) sin²θ),
    F = (R_s + R_p)/2. The radicands are floored at 1e-300 (BBM: safe_sqrt at 0) so that tangents stay finite
    where they vanish (k = 0 with η < 1 past the critical angle)."""
    c2 = x * x
    s2 = 1.0 - c2
    t = eta * eta - k * k - s2
    a2b2 = jnp.sqrt(jnp.maximum(t * t + 4.0 * eta * eta * k * k, 1e-300))
    a = jnp.sqrt(jnp.maximum(0.5 * (a2b2 + t), 1e-300))
    a2c = 2.0 * a * x
    rs = (a2b2 - a2c + c2) / (a2b2 + a2c + c2)
    rp = rs * (c2 * a2b2 - (a2c - s2) * s2) / (c2 * a2b2 + (a2c + s2) * s2)
    return 0.5 * (rs + rp)


def epd_dg(p, wi, wo):
    """D_EPD(h) G(wi, wo) / (4 cos θi cos θo), the lobe without its Fresnel factor, (...,); also returns
    (mask, h·wi)."""
    ci, co = wi[..., 2], wo[..., 2]
    m = (ci > 0) & (co > 0)
    cis, cos_ = jnp.where(m, ci, 1.0), jnp.where(m, co, 1.0)
    h = jnp.where(m[..., None], half_vector(wi, wo), jnp.array([0.0, 0.0, 1.0]))
    x = jnp.where(m, jnp.clip(dot(h, wi), 0.0, 1.0), 1.0)
    b, q = p["beta"], p["p"]
    g = g_van_ginneken(nd.lambda_epd(cis, b, q), nd.lambda_epd(cos_, b, q), van_ginneken_lambda(wi, wo))
    tan2 = (h[..., 0] ** 2 + h[..., 1] ** 2) / (h[..., 2] ** 2)  # h_z ≥ cos 45° > 0 (`nd.d_epd`)
    v = nd.d_epd(h[..., 2], b, q, tan2) * g / (4.0 * cis * cos_)
    return jnp.where(m, v, 0.0), m, x


def epd_lobe(p, wi, wo):
    """D_EPD G_vanGinneken F_conductor(η, k, h·wi) / (4 cos θi cos θo) (module docstring), (..., 3)."""
    v, m, x = epd_dg(p, wi, wo)
    v = jnp.where(m, v * complex_fresnel(x, p["eta"], p["k"]), 0.0)
    return jnp.broadcast_to(v[..., None], v.shape + (3,))


EPD = register(
    linear_model(
        "epd",
        (BETA, P, ETA, K),
        epd_lobe,
        "Holzschuch & Pacanowski 2017 EPD microfacet: kd/π + ks D_EPD G_vanGinneken F(η+ik)/(4 cosθi cosθo).",
        energy_conserving=True,
        tags=("post-ngan",),
        sampling_roughness=roughness_of("beta"),
        eval_cost=10.0,
        space=FitSpace(
            (BETA, P, ETA, K),
            identifiable=(("beta", 0.05, 0.4), ("p", 0.5, 2.0), ("eta", 0.5, 2.5), ("k", 0.5, 4.0)),
            # the conductor Fresnel's (η, k) give the cost local minima that the default grid (4 points per
            # axis in 4-D, 256 starts) misses (one of 3 recovery seeds stopped at k = 20, error 3e-3 of the RMS);
            # 5 per axis (625 starts, `grid_points` 80) with 6 LM starts finds the global one. The grid is
            # scored on every 4th coarse bin: its numerical Λ makes each start cost ~10 closed-form lobes
            grid_points=80,
            n_starts=6,
            grid_bins=4,
        ),
    )
)
