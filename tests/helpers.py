"""Helpers shared by the model tests: direction pairs, parameter draws, white-furnace quadrature."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from brdffit.fit.space import coordinates, to_param
from brdffit.models import REGISTRY, LinearModel


def dirs(cos_t, phi):
    s = np.sqrt(np.maximum(0.0, 1 - cos_t**2))
    return np.stack([s * np.cos(phi), s * np.sin(phi), cos_t], -1)


def random_pairs(n, seed=0, grazing=True):
    """n random (wi, wo) in the upper hemisphere; with `grazing`, the first 7 are normal, grazing (1e-3, 1e-6),
    retro-reflection and the exact mirror direction."""
    rng = np.random.default_rng(seed)
    ci = rng.uniform(0.0, 1.0, n)
    co = rng.uniform(0.0, 1.0, n)
    if grazing:
        ci[:5] = [1.0, 1e-3, 1e-6, 0.5, 1.0]
        co[:5] = [1.0, 1e-3, 0.5, 1e-6, 0.2]
    wi = dirs(ci, rng.uniform(0, 2 * np.pi, n))
    wo = dirs(co, rng.uniform(0, 2 * np.pi, n))
    if grazing:
        wo[5] = wi[5]  # retro
        wo[6] = wi[6] * np.array([-1, -1, 1])  # exact mirror
    return wi, wo


def uniform_hemisphere(rng, m, cos_min=0.02):
    """m directions uniform in (cos θ, φ) with cos θ in [cos_min, 1)."""
    c = rng.uniform(cos_min, 1.0, m)
    return dirs(c, rng.uniform(0, 2 * np.pi, m))


def float32_rounded(v):
    """v rounded to float32 and back (the precision Mitsuba's scalar variants take directions in)."""
    return v.astype(np.float32).astype(np.float64)


def lobe_pairs(n, seed, alpha=None, cos_min=0.02):
    """n random direction pairs, both directions with cos θ ≥ cos_min, rounded to float32: uniform in
    (cos θ, φ); with `alpha`, half of them instead have wo = reflect(wi, h) with h drawn around the normal at
    slope scale α, so that narrow lobes are sampled where they are not negligible (the comparisons against
    Mitsuba 3: tests/test_mitsuba.py, tests/test_export_mitsuba.py)."""
    rng = np.random.default_rng(seed)
    wi, wo = uniform_hemisphere(rng, n, cos_min), uniform_hemisphere(rng, n, cos_min)
    if alpha is not None:
        k = n // 2
        got_i, got_o = [], []
        while sum(len(x) for x in got_i) < k:
            a = uniform_hemisphere(rng, 4 * k, cos_min)
            h = np.concatenate([-rng.normal(size=(4 * k, 2)) * alpha, np.ones((4 * k, 1))], -1)
            h /= np.linalg.norm(h, axis=-1, keepdims=True)
            b = 2 * np.sum(a * h, -1, keepdims=True) * h - a
            ok = b[:, 2] > cos_min
            got_i.append(a[ok])
            got_o.append(b[ok])
        wi[:k], wo[:k] = np.concatenate(got_i)[:k], np.concatenate(got_o)[:k]
    return float32_rounded(wi), float32_rounded(wo)


def mitsuba_f(bsdf, wi, wo):
    """f(wi, wo) from a Mitsuba 3 BSDF's eval (which returns f·cos θo) in the local frame, float64 (n, 3). The
    caller has imported mitsuba and set its variant."""
    import mitsuba as mi

    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))  # identity: local = world
    out = np.empty((len(wi), 3))
    for j, (a, b) in enumerate(zip(wi, wo, strict=True)):
        si.wi = mi.Vector3f(*a)
        v = bsdf.eval(ctx, si, mi.Vector3f(*b))
        out[j] = [v[0], v[1], v[2]]
    return out / wo[:, 2:3]


def registered(kind=None) -> list[str]:
    """Registry names (in registration order), optionally only the `LinearModel`s (fittable)."""
    return [n for n, m in REGISTRY.items() if kind is None or isinstance(m, kind)]


def fittable() -> list[str]:
    """The registered models the engine fits: every linear-in-albedo model and every plain model with a
    fit space (brdffit.fit.direct)."""
    return [n for n in registered() if REGISTRY[n].fittable]


def box_params(model, u: float) -> dict:
    """Every param of `model` at box coordinate u of its bounds (the fitter's map: log-linear for wide positive
    ranges); unbounded albedos take u·2·default."""
    out = {}
    for p in model.params:
        if np.isfinite(p.upper):
            v = float(to_param(p, jnp.asarray(u)))
        else:
            v = 2.0 * u * p.default
        out[p.name] = jnp.full(p.shape, v, dtype=jnp.float64)
    return out


def draw_identifiable(model: LinearModel, rng) -> dict:
    """Random full params of a fittable model inside its identifiable ranges (`FitSpace.identifiable`; the
    middle half of the box otherwise), in canonical form, with random albedos."""
    space = model.fit_space()
    ranges = {name: (lo, hi) for name, lo, hi in space.identifiable}
    values = {}
    for p in space.params:
        if p.name in ranges:
            lo, hi = ranges[p.name]
        else:
            lo, hi = float(to_param(p, jnp.asarray(0.25))), float(to_param(p, jnp.asarray(0.75)))
        log = lo > 0 and hi / lo > 20
        n = 3 if p.rgb else None
        v = np.exp(rng.uniform(np.log(lo), np.log(hi), n)) if log else rng.uniform(lo, hi, n)
        values[p.name] = jnp.asarray(v)
    shape = space.to_shape(values)
    out = {k: np.asarray(v).tolist() for k, v in shape.items()}
    if isinstance(model, LinearModel):
        if model.diffuse:
            out["kd"] = rng.uniform(0.02, 0.5, 3).tolist()
        for a in model.lobe_albedos:
            out[a.name] = rng.uniform(0.05, 1.0, 3).tolist()
    return space.canonical(out)


# ------------------------------------------------------------------------------ white-furnace quadrature


def _gl(a, b, n):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * (x + 1) + a, 0.5 * (b - a) * w


def _composite(breaks, n):
    xs, ws = zip(*(_gl(a, b, n) for a, b in zip(breaks[:-1], breaks[1:], strict=True)), strict=True)
    return np.concatenate(xs), np.concatenate(ws)


def albedo_nodes(theta_i, width, n=14):
    """Product Gauss–Legendre nodes for ∫ · cos θo dωo over the upper hemisphere of wo, composite in θo and
    φo with breakpoints at multiples of `width` around the mirror direction (θo = θi, φo = π) so that narrow
    lobes are resolved; φo ∈ [0, π] (mirror symmetry of isotropic BRDFs with wi in the xz plane). Fixed sizes
    (zero-length segments get zero weight) so one jit covers every configuration."""
    offs = width * np.array([0.5, 1, 2, 4, 8, 16])
    tb = np.sort(np.clip(np.concatenate([[0, np.pi / 2, theta_i], theta_i - offs, theta_i + offs]), 0, np.pi / 2))
    t, wt = _composite(tb, n)
    pw = offs / max(np.sin(theta_i), width)
    pb = np.sort(np.clip(np.concatenate([[0, np.pi], np.pi - pw]), 0, np.pi))
    ph, wp = _composite(pb, n)
    T, P = np.meshgrid(t, ph, indexing="ij")
    W = 2 * np.outer(wt * np.sin(t) * np.cos(t), wp)
    wo = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1)
    return wo.reshape(-1, 3), W.reshape(-1)


def albedo_nodes_half(theta_i, axes, n_r=160, n_phi=256):
    """Nodes and weights for ∫ · cos θo dωo of a lobe around the half vector with widths `axes` = (αx, αy), in
    stretched slope space (an anisotropic lobe's narrow ridge is then round): the half vector's slope
    (−h_x/h_z, −h_y/h_z) = (αx r cos ψ, αy r sin ψ), r = e^t (Gauss–Legendre in t ∈ [−14, 7] and ψ), wo the
    reflection of wi about h. dωo = 4 (wi·h) dωh, dωh = h_z³ d²slope = h_z³ αx αy r² dt dψ. Nodes with wo below
    the horizon or wi·h ≤ 0 get zero weight (the lobe is zero there)."""
    ax, ay = axes
    t, wt = np.polynomial.legendre.leggauss(n_r)
    t, wt = 10.5 * t - 3.5, 10.5 * wt
    ps, wp = np.polynomial.legendre.leggauss(n_phi)
    ps, wp = np.pi * (ps + 1), np.pi * wp
    r = np.exp(t)[:, None]
    sx, sy = ax * r * np.cos(ps)[None, :], ay * r * np.sin(ps)[None, :]
    hz = 1.0 / np.sqrt(1.0 + sx**2 + sy**2)
    h = np.stack([-sx * hz, -sy * hz, hz], -1)
    wi = np.array([np.sin(theta_i), 0.0, np.cos(theta_i)])
    hw = h @ wi
    wo = 2.0 * hw[..., None] * h - wi
    ok = (hw > 0) & (wo[..., 2] > 0)
    w = np.where(ok, 4.0 * hw * hz**3 * ax * ay * r**2 * wt[:, None] * wp[None, :] * wo[..., 2], 0.0)
    return wo.reshape(-1, 3), w.reshape(-1)


def albedos(model, configs, n=14, half=False):
    """configs: list of (params dict, θi, width) -> directional albedo of channel 0, one jit for all. With
    `half`, width is a lobe's (αx, αy) and the nodes are `albedo_nodes_half`'s."""
    nodes = [albedo_nodes_half(t, w) if half else albedo_nodes(t, w, n) for _, t, w in configs]
    wo = np.stack([n[0] for n in nodes])
    wts = np.stack([n[1] for n in nodes])
    wi = np.stack([np.broadcast_to([np.sin(t), 0.0, np.cos(t)], wo.shape[1:]) for _, t, _ in configs])
    P = {k: jnp.stack([jnp.asarray(c[0][k]) for c in configs]) for k in configs[0][0]}
    # one configuration at a time (lax.map): a numerical Λ (EPD's 256-node rule) over every node of every
    # configuration at once would need ~100 GB
    f = jax.jit(lambda P, a, b: jax.lax.map(lambda x: model.eval(*x), (P, a, b)))(P, jnp.asarray(wi), jnp.asarray(wo))
    return np.sum(np.asarray(f)[..., 0] * wts, axis=-1)


__all__ = [
    "albedo_nodes", "albedos", "box_params", "coordinates", "dirs", "draw_identifiable", "fittable",
    "random_pairs", "registered",
]
