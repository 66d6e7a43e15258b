"""Tests of the `he` model (brdffit/models/he.py) against an independent scalar reference of HE_MODEL.md."""

from __future__ import annotations

import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from shared_data import PUBLISHED_DIR, need_shared

import brdffit  # noqa: F401  (enables float64)
import brdffit.models.he as he
from brdffit.models import get_model

HE_FITS = PUBLISHED_DIR / "ngan_he.fit"

EPS = 2.220446049250313e-16
LAM = (0.645, 0.526, 0.444)
RTOL = 1e-10
# Absolute floor of the comparisons with the reference. (1) The lobe truncates the series where a bound on its
# value is below he.TRUNC (1e-30 1/sr per unit ks; see he._series_bound): there it returns 0. (2) XLA on CPU
# flushes subnormals to zero, Python (like BBM's g++ build) keeps them; where every channel's series terms are
# subnormal this changes BBM's adaptive stop, so values below ~1e-250 differ. Nothing physical is that small (lobe
# peaks 1e-4 .. 1e4); above the floor the agreement is ~1e-12 relative.
ATOL = he.TRUNC


# --------------------------------------------------------------------------------------------------------------
# Independent reference: plain Python floats and `math`, written from HE_MODEL.md §1–§7, one pair at a time.
# --------------------------------------------------------------------------------------------------------------


def _ref_s1(c, sigma0, tau):
    """§2: S1 = (1 − ½erfc a)/(1 + Λ(a)), a = τ cotθ/(2σ0), Λ = e^{−a²}/(2√π a) − ½erfc a; S1 = 1 at σ0 < ε."""
    if sigma0 < EPS:
        return 1.0
    s = math.sqrt(max(0.0, 1.0 - c * c))
    tan = s / c
    cot = math.inf if tan == 0.0 else 1.0 / tan
    a = tau * cot / (2.0 * sigma0)
    if math.isinf(a):
        return 1.0  # Λ(+∞) = 0, erfc(+∞) = 0
    lam = math.exp(-a * a) / (2.0 * math.sqrt(math.pi) * a) - 0.5 * math.erfc(a)
    return (1.0 - 0.5 * math.erfc(a)) / (1.0 + lam)


def _ref_sigma(ci, co, sigma0, tau):
    """§3: effective σ by exactly 4 Newton steps on x e^{x²/2} = f0."""
    if sigma0 <= EPS:
        return 0.0

    def k(c):
        s = math.sqrt(max(0.0, 1.0 - c * c))
        tan = s / c
        return tan * math.erfc(tau / (2.0 * sigma0 * tan)) if tan > EPS else 0.0

    f0 = (k(ci) + k(co)) / math.sqrt(8.0 * math.pi)
    x = f0 if f0 <= 1.0 else math.sqrt(2.0 * math.log(f0))
    for _ in range(4):
        d = (1.0 + x * x) * math.exp(x * x / 2.0)
        if d > EPS:
            x = x - (x * math.exp(x * x / 2.0) - f0) / d
    return sigma0 / math.sqrt(1.0 + x * x)


def _ref_fresnel(eta, c):
    """§5: Cook Fresnel, literally."""
    g = math.sqrt(max(0.0, eta * eta + c * c - 1.0))
    return max(0.0, 0.5 * ((g - c) / (g + c)) ** 2 * (1.0 + ((c * (g + c) - 1.0) / (c * (g - c) + 1.0)) ** 2))


def _ref_d(sigma, tau, vxy2, vz):
    """§6: D_c with the series / rough blend and BBM's adaptive stop (ε = 2.22e−16, M = 64)."""
    g = [(2.0 * math.pi * sigma * vz / lam) ** 2 for lam in LAM]
    n = [math.pi**2 * tau**2 / (4.0 * lam**2) for lam in LAM]
    e = [math.pi**2 * tau**2 * vxy2 / lam**2 for lam in LAM]
    ghat = min(g)
    if ghat > 18.0:
        r = [math.exp(-e[c] / g[c]) / g[c] for c in range(3)]
        w = min(max(ghat - 18.0, 0.0), 1.0)
    else:
        r, w = [0.0, 0.0, 0.0], 0.0
    t_sum = [0.0, 0.0, 0.0]
    if ghat <= 19.0:
        prod = [1.0, 1.0, 1.0]
        prev = 0.0  # t_0 := 0
        for m in range(1, 65):
            t = []
            for c in range(3):
                prod[c] *= g[c] / m
                t.append(math.exp(-g[c] - e[c] / m) * prod[c] / m)
                t_sum[c] += t[c]
            tmin = min(t)
            if tmin < EPS and tmin < prev:
                break
            prev = tmin
    return [n[c] * ((1.0 - w) * t_sum[c] + w * r[c]) for c in range(3)], ghat


def ref_he(wi, wo, sigma0, tau, eta):
    """f_dd (3 floats) and ĝ, HE_MODEL.md §7: F S G D/(π cosθi cosθo), 0 unless both z > 0."""
    ix, iy, iz = (float(t) for t in wi)
    ox, oy, oz = (float(t) for t in wo)
    if not (iz > 0.0 and oz > 0.0):
        return [0.0, 0.0, 0.0], 0.0
    io = ix * ox + iy * oy + iz * oz
    vx, vy, vz = ix + ox, iy + oy, iz + oz
    vxy2 = vx * vx + vy * vy
    hz = vz / math.sqrt(vxy2 + vz * vz)
    s = _ref_s1(iz, sigma0, tau) * _ref_s1(oz, sigma0, tau)
    sigma = _ref_sigma(iz, oz, sigma0, tau)
    gfac = 2.0 * (1.0 + io) / (hz * hz)  # §4 closed form
    f = _ref_fresnel(eta, math.sqrt(max(0.0, (1.0 + io) / 2.0)))
    d, ghat = _ref_d(sigma, tau, vxy2, vz)
    return [f * s * gfac * dc / (math.pi * iz * oz) for dc in d], ghat


def ref_batch(wi, wo, sigma0, tau, eta):
    out = [ref_he(a, b, sigma0, tau, eta) for a, b in zip(wi, wo, strict=True)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


# --------------------------------------------------------------------------------------------------------------
# Directions
# --------------------------------------------------------------------------------------------------------------


def _sph(theta, phi):
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def sample_pairs(rng, n_uniform, n_spec, max_dev=0.3):
    """Uniform hemisphere pairs plus pairs near the mirror direction (deviations log-uniform in
    [1e-4, max_dev] rad), where the narrow series-regime lobes live."""
    wi = _sph(np.arccos(rng.random(n_uniform + n_spec)), 2 * np.pi * rng.random(n_uniform + n_spec))
    wo_u = _sph(np.arccos(rng.random(n_uniform)), 2 * np.pi * rng.random(n_uniform))
    ti = np.arccos(wi[n_uniform:, 2])
    pi = np.arctan2(wi[n_uniform:, 1], wi[n_uniform:, 0])
    dev = np.exp(rng.uniform(np.log(1e-4), np.log(max_dev), n_spec))
    mir = _sph(np.clip(ti + dev * rng.standard_normal(n_spec), 0, 1.56), pi + np.pi)
    wo = np.concatenate([wo_u, mir], axis=0)
    return wi, wo


def special_pairs():
    """θ = 0, wi = wo, grazing 89.9°, retro, mirror, one-grazing-one-normal."""
    g = np.radians(89.9)
    z = np.array([0.0, 0.0, 1.0])
    pairs = [
        (z, z),
        (z, _sph(0.7, 0.3)),
        (_sph(0.5, 1.0), z),
        (_sph(0.6, 0.4), _sph(0.6, 0.4)),  # wi = wo (inside BBM's G = 1 cone)
        (_sph(g, 0.0), _sph(g, np.pi)),  # grazing mirror
        (_sph(g, 0.0), _sph(g, 0.0)),  # grazing retro
        (_sph(g, 0.0), _sph(g, 0.5 * np.pi)),
        (_sph(g, 0.2), z),
        (z, _sph(g, 2.0)),
        (_sph(0.3, 0.0), _sph(0.3, np.pi)),  # mirror
        (_sph(1e-9, 0.0), _sph(1e-9, np.pi)),  # almost normal
    ]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


# Parameter sets: (sigma0, tau, eta). ĝ at normal incidence = (4π σ0/0.645)²: 18 ↔ σ0 = 0.2178, 19 ↔ 0.2238.
PARAM_SETS = {
    "series-smooth": (0.01, 28.0, 1.26),
    "series-short-tau": (0.05, 4.0, 1.5),
    "series-high-eta": (0.15, 40.0, 15.0),
    "blend-normal": (0.2207, 28.0, 1.5),
    "blend-low-tau": (0.2207, 3.0, 1.3),
    "rough-mid": (0.7, 28.0, 1.5),
    "rough-steep": (8.74, 3.97, 2.0),
    "rough-extreme": (20.0, 0.5, 30.0),
    "very-smooth": (0.001, 300.0, 1.01),
    "defaults": (0.18, 3.0, 1.3),
}


# All evaluations go through a few jitted functions with per-point params, padded to power-of-two batch sizes,
# so the whole file compiles each transform only once or twice.
_he_jit = jax.jit(he.he_dd)
_regime_jit = jax.jit(he.regime)
_model_eval_jit = jax.jit(lambda p, wi, wo: get_model("he").eval(p, wi, wo))


@jax.jit
def _jvp3_jit(s, t, e, wi, wo):
    """d f_dd/d(sigma, tau, eta) per point (params per point): shape (3, n, 3), by forward mode."""
    f = lambda s, t, e: he.he_dd(s, t, e, wi, wo)
    one, zero = jnp.ones_like(s), jnp.zeros_like(s)
    basis = [(one, zero, zero), (zero, one, zero), (zero, zero, one)]
    return jnp.stack([jax.jvp(f, (s, t, e), b)[1] for b in basis])


def _padded(fn, sigma0, tau, eta, wi, wo):
    wi, wo = np.asarray(wi, dtype=np.float64), np.asarray(wo, dtype=np.float64)
    n = len(wi)
    size = max(256, 1 << (n - 1).bit_length())
    ps = [np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)) for x in (sigma0, tau, eta)]
    ps = [np.concatenate([x, np.full(size - n, x[0])]) for x in ps]
    fill = np.tile([0.0, 0.0, 1.0], (size - n, 1))
    out = fn(
        *(jnp.asarray(x) for x in ps), jnp.asarray(np.concatenate([wi, fill])), jnp.asarray(np.concatenate([wo, fill]))
    )
    return np.asarray(out)[..., :n, :] if np.ndim(out) > 1 else np.asarray(out)[:n]


def ev(sigma0, tau, eta, wi, wo):
    """f_dd (n, 3); params scalars or one per pair."""
    return _padded(_he_jit, sigma0, tau, eta, wi, wo)


def regime(sigma0, tau, wi, wo):
    return _padded(lambda s, t, e, a, b: _regime_jit(s, t, a, b), sigma0, tau, 1.0, wi, wo)


def jvp3(sigma0, tau, eta, wi, wo):
    """(3 params, n, 3 channels) forward-mode derivatives."""
    return _padded(_jvp3_jit, sigma0, tau, eta, wi, wo)


def model_eval(params, wi, wo):
    wi, wo = np.asarray(wi), np.asarray(wo)
    n = len(wi)
    size = max(256, 1 << (n - 1).bit_length())
    fill = np.tile([0.0, 0.0, 1.0], (size - n, 1))
    out = _model_eval_jit(params, jnp.asarray(np.concatenate([wi, fill])), jnp.asarray(np.concatenate([wo, fill])))
    return np.asarray(out)[:n]


def _assert_close(got, ref, rtol=RTOL, atol=ATOL):
    got, ref = np.asarray(got), np.asarray(ref)
    assert got.shape == ref.shape
    assert np.all(np.isfinite(got))
    err = np.abs(got - ref)
    bad = err > rtol * np.abs(ref) + atol
    assert not bad.any(), (
        f"{bad.sum()} mismatches, worst rel {np.max(err / (np.abs(ref) + 1e-300)):.3e} "
        f"at {np.argwhere(bad)[:3].tolist()}: got {got[bad][:3]} ref {ref[bad][:3]}"
    )


@pytest.fixture(scope="module")
def pairs():
    rng = np.random.default_rng(1991)
    wi, wo = sample_pairs(rng, 120, 120)
    swi, swo = special_pairs()
    return np.concatenate([swi, wi]), np.concatenate([swo, wo])


# --------------------------------------------------------------------------------------------------------------
# Agreement with the reference
# --------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_matches_reference(name, pairs):
    sigma0, tau, eta = PARAM_SETS[name]
    wi, wo = pairs
    ref, ghat = ref_batch(wi, wo, sigma0, tau, eta)
    _assert_close(ev(sigma0, tau, eta, wi, wo), ref)
    # the regime the JAX code sees is the reference's
    np.testing.assert_allclose(regime(sigma0, tau, wi, wo), ghat, rtol=1e-12)
    assert np.all(ref >= 0.0) and ref.max() > 0.0


def test_reference_covers_all_regimes(pairs):
    """The parameter sets above exercise the pure series, the blend zone and the pure rough branch."""
    wi, wo = pairs
    counts = {"series": 0, "blend": 0, "rough": 0}
    for sigma0, tau, _ in PARAM_SETS.values():
        ghat = regime(sigma0, tau, wi, wo)
        counts["series"] += int(np.sum(ghat <= 18.0))
        counts["blend"] += int(np.sum((ghat > 18.0) & (ghat <= 19.0)))
        counts["rough"] += int(np.sum(ghat > 19.0))
    assert counts["series"] > 500 and counts["rough"] > 500 and counts["blend"] >= 5, counts


def test_blend_zone_dense():
    """Pairs chosen inside 18 < ĝ ≤ 19 (near-normal, σ0 just above the threshold) match the reference."""
    rng = np.random.default_rng(7)
    sigma0, tau, eta = 0.2207, 28.0, 1.5  # ĝ(normal) ≈ 18.46
    wi = _sph(rng.uniform(0.0, 0.12, 60), rng.uniform(0, 2 * np.pi, 60))
    wo = _sph(rng.uniform(0.0, 0.12, 60), rng.uniform(0, 2 * np.pi, 60))
    ref, ghat = ref_batch(wi, wo, sigma0, tau, eta)
    assert np.sum((ghat > 18.0) & (ghat <= 19.0)) >= 40
    _assert_close(ev(sigma0, tau, eta, wi, wo), ref)


_FIT_RE = re.compile(
    r"^(?P<name>[\w-]+)\s*=\s*Aggregate\(\s*Lambertian\(\s*albedo\s*=\s*\[(?P<kd>[^\]]*)\]\s*\)\s*,\s*"
    r"NganHe\(\s*albedo\s*=\s*\[(?P<ks>[^\]]*)\]\s*,\s*autocorrelation\s*=\s*(?P<tau>[-+.\deE]+)\s*,\s*"
    r"roughness\s*=\s*(?P<sigma>[-+.\deE]+)\s*,\s*eta\s*=\s*(?P<eta>[-+.\deE]+)\s*\)\s*\)\s*$"
)


@pytest.fixture(scope="module")
def published_fits():
    need_shared(HE_FITS)
    fits = {}
    for line in HE_FITS.read_text().splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = _FIT_RE.match(line.strip())
        assert m, f"unparsed line in {HE_FITS.name}: {line!r}"
        fits[m["name"]] = {
            "kd": [float(t) for t in m["kd"].split(",")],
            "ks": [float(t) for t in m["ks"].split(",")],
            "tau": float(m["tau"]),
            "sigma": float(m["sigma"]),
            "eta": float(m["eta"]),
        }
    return fits


def test_published_fits_match_reference(published_fits):
    fits = published_fits
    assert len(fits) == 86
    names = sorted(fits)
    rng = np.random.default_rng(2005)
    swi, swo = special_pairs()
    wi, wo = sample_pairs(rng, 20, 30, max_dev=0.1)
    wi, wo = np.concatenate([swi, wi]), np.concatenate([swo, wo])
    n = len(wi)
    col = lambda k: np.repeat([fits[name][k] for name in names], n)
    got = ev(col("sigma"), col("tau"), col("eta"), np.tile(wi, (len(names), 1)), np.tile(wo, (len(names), 1)))
    got = got.reshape(len(names), n, 3)
    assert np.all(np.isfinite(got)) and np.all(got >= 0)
    n_rough = 0
    for k, name in enumerate(names):
        p = fits[name]
        ref, ghat = ref_batch(wi, wo, p["sigma"], p["tau"], p["eta"])
        n_rough += int(ghat[0] > 19.0)  # special pair 0 is (n, n): normal incidence
        if p["eta"] == 1.0:
            # §8.2: Cook Fresnel is 0 at η = 1; the literal formula leaves round-off (~1e-34), we give exactly 0.
            assert np.all(got[k] == 0.0), name
            scale = ev(p["sigma"], p["tau"], 1.5, wi, wo).max()  # the same lobe with a live Fresnel
            assert np.all(np.abs(ref) <= 1e-25 * scale), name
            continue
        assert ref.max() > 1e-3, name
        _assert_close(got[k], ref)
    # HE_MODEL.md §7: the rough regime holds for 61 of the 86 fits at normal incidence (σ0 > 0.224 µm)
    assert n_rough == 61


def test_published_fits_whole_brdf(published_fits):
    """MODEL.eval = kd/π + ks·f_dd with the parsed published kd, ks (reference from HE_MODEL.md §0)."""
    model = get_model("he")
    wi, wo = special_pairs()
    for name in ("white-acrylic", "brass", "green-fabric", "black-obsidian"):
        p = published_fits[name]
        f = model_eval(model.params_from(p), wi, wo)
        lobe = ref_batch(wi, wo, p["sigma"], p["tau"], p["eta"])[0]
        ref = np.asarray(p["kd"]) / math.pi + np.asarray(p["ks"]) * lobe
        _assert_close(f, ref, rtol=1e-10, atol=1e-20 if p["eta"] == 1.0 else ATOL * max(p["ks"]))


# --------------------------------------------------------------------------------------------------------------
# Closed forms and properties
# --------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("params", [(0.7, 28.0, 1.5), (2.11, 10.0, 7.0), (8.74, 3.97, 1.2)])
def test_rough_regime_closed_form(params):
    """ĝ > 19: f_dd = F S D_B(m = 2σ/τ)/(4 cosθi cosθo), the same in all channels (HE_MODEL.md §7)."""
    sigma0, tau, eta = params
    rng = np.random.default_rng(3)
    wi, wo = sample_pairs(rng, 128, 128, max_dev=0.5)
    keep = regime(sigma0, tau, wi, wo) > 19.0
    assert keep.sum() > 100
    wi, wo = wi[keep], wo[keep]
    got = ev(sigma0, tau, eta, wi, wo)
    ci, co = wi[:, 2], wo[:, 2]
    v = wi + wo
    h = v / np.linalg.norm(v, axis=-1, keepdims=True)
    cos_h = h[:, 2]
    tan2_h = (1.0 - cos_h**2) / cos_h**2
    sigma = np.array([_ref_sigma(a, b, sigma0, tau) for a, b in zip(ci, co, strict=True)])
    m = 2.0 * sigma / tau
    d_b = np.exp(-tan2_h / m**2) / (np.pi * m**2 * cos_h**4)
    s = np.array([_ref_s1(a, sigma0, tau) * _ref_s1(b, sigma0, tau) for a, b in zip(ci, co, strict=True)])
    f = np.array([_ref_fresnel(eta, c) for c in np.sum(wi * h, axis=-1)])
    closed = f * s * d_b / (4.0 * ci * co)
    assert closed.max() > 1e-3
    for c in range(3):
        _assert_close(got[:, c], closed)


def test_reciprocity_positivity(pairs):
    wi, wo = pairs
    for sigma0, tau, eta in PARAM_SETS.values():
        a = ev(sigma0, tau, eta, wi, wo)
        b = ev(sigma0, tau, eta, wo, wi)
        assert np.all(np.isfinite(a)) and np.all(a >= 0.0)
        _assert_close(a, b, rtol=1e-10, atol=0.0)


_HORIZON_DIRS = np.array(
    [
        [0.0, 0.0, 1.0],
        [0.6, 0.0, 0.8],
        [1.0, 0.0, 0.0],
        [0.6, 0.0, -0.8],
        [0.0, 0.0, -1.0],
        [0.99999998, 0.0, 2e-4],
        [np.sin(np.radians(89.9)), 0.0, np.cos(np.radians(89.9))],
        [1.0, 0.0, 1e-30],
        [0.0, 1.0, 1e-200],
        [-0.8, 0.0, 0.6],
    ]
)


def test_zero_below_horizon_and_no_nan():
    """All pairs of: normal, 36.9°, horizon (z = 0), below, grazing 89.99°, 89.9°, z = 1e-30, 1e-200."""
    wi = np.repeat(_HORIZON_DIRS, len(_HORIZON_DIRS), axis=0)
    wo = np.tile(_HORIZON_DIRS, (len(_HORIZON_DIRS), 1))
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    model = get_model("he")
    kd, ks = np.array([0.1, 0.2, 0.3]), np.array([1.0, 2.0, 3.0])
    for sigma0, tau, eta in PARAM_SETS.values():
        f = ev(sigma0, tau, eta, wi, wo)
        assert np.all(np.isfinite(f)) and np.all(f >= 0.0)
        assert np.all(f[~up] == 0.0)
        assert np.any(f[up] > 0.0)
        params = model.params_from({"kd": kd, "ks": ks, "sigma": sigma0, "tau": tau, "eta": eta})
        full = model_eval(params, wi, wo)
        assert np.all(full[~up] == 0.0)
        np.testing.assert_allclose(full[up], kd / np.pi + ks * f[up], rtol=1e-14)


def test_eta_one_is_exactly_zero(pairs):
    wi, wo = pairs
    for sigma0, tau, _ in PARAM_SETS.values():
        assert np.all(ev(sigma0, tau, 1.0, wi, wo) == 0.0)
    c = jnp.linspace(1e-6, 1.0, 1001)
    assert np.all(np.asarray(he.fresnel_cook(1.0, c)) == 0.0)
    # Cook Fresnel at normal incidence is the dielectric F0 = ((η − 1)/(η + 1))²; agrees with the literal form
    np.testing.assert_allclose(float(he.fresnel_cook(1.5, 1.0)), 0.04, rtol=1e-14)
    cs = np.linspace(0.01, 1.0, 50)
    for eta in (1.01, 1.5, 15.0):
        np.testing.assert_allclose(
            np.asarray(he.fresnel_cook(eta, jnp.asarray(cs))), [_ref_fresnel(eta, c) for c in cs], rtol=1e-12
        )


def test_components():
    """Limits stated in HE_MODEL.md: S1(0) = 1, S1 ≈ √π a → 0 at grazing; σ = σ0 at normal incidence, smaller at
    grazing; G(wi = wo) = 4/cos²θ; 4 Newton steps solve Eq. 81 to ~1e-6 relative."""
    assert float(he.shadowing1(0.5, 10.0, 1.0)) == 1.0
    a = 10.0 * 1e-6 / (2 * 0.5 * math.sqrt(1 - 1e-12))
    np.testing.assert_allclose(float(he.shadowing1(0.5, 10.0, 1e-6)), math.sqrt(math.pi) * a, rtol=1e-4)
    for c in (1e-3, 0.1, 0.5, 0.9):
        np.testing.assert_allclose(float(he.shadowing1(0.5, 10.0, c)), _ref_s1(c, 0.5, 10.0), rtol=1e-13)
    assert float(he.effective_sigma(0.7, 28.0, 1.0, 1.0)) == 0.7
    assert float(he.effective_sigma(0.7, 28.0, 0.05, 0.05)) < 0.7
    w = jnp.asarray(_sph(0.6, 0.4))
    np.testing.assert_allclose(float(he.geometric_factor(w, w)), 4.0 / math.cos(0.6) ** 2, rtol=1e-14)
    for c in (0.05, 0.2, 0.5):
        sigma0, tau = 2.0, 5.0
        s = float(he.effective_sigma(sigma0, tau, c, c))
        np.testing.assert_allclose(s, _ref_sigma(c, c, sigma0, tau), rtol=1e-13)
        x = math.sqrt((sigma0 / s) ** 2 - 1.0)
        tan = math.sqrt(1 - c * c) / c
        f0 = 2.0 * tan * math.erfc(tau / (2.0 * sigma0 * tan)) / math.sqrt(8.0 * math.pi)
        assert abs(x * math.exp(x * x / 2.0) - f0) <= 1e-4 * f0


def test_registry():
    model = get_model("he")
    assert model is he.MODEL
    assert model.param_names == ("kd", "ks", "sigma", "tau", "eta")
    assert [(p.name, p.lower, p.upper, p.default, p.shape) for p in model.shape_params] == [
        ("sigma", 0.001, 20.0, 0.18, ()),
        ("tau", 0.5, 300.0, 3.0, ()),
        ("eta", 1.0, 30.0, 1.3, ()),
    ]
    assert model.reciprocal and not model.energy_conserving and model.fitted
    wi, wo = special_pairs()
    d = model.defaults()
    np.testing.assert_allclose(
        np.asarray(jax.jit(model.lobe)(d, jnp.asarray(wi), jnp.asarray(wo))),
        ev(d["sigma"], d["tau"], d["eta"], wi, wo),
        rtol=1e-12,
    )


# --------------------------------------------------------------------------------------------------------------
# Forward-mode derivatives
# --------------------------------------------------------------------------------------------------------------

# (sigma0, tau, eta, θi, φi, θo, φo): away from the blend kinks (ĝ = 18, 19) and the Newton start switch
FD_POINTS = np.array(
    [
        (0.05, 4.0, 1.5, 0.4, 0.0, 0.42, np.pi + 0.01),  # series
        (0.12, 28.0, 1.21, 0.2, 0.3, 0.2, 0.3 + np.pi + 0.002),  # series, narrow lobe
        (0.15, 10.0, 3.0, 1.2, 0.0, 1.25, 3.0),  # series, grazing-ish
        (0.01, 28.0, 1.26, 0.6, 0.0, 0.6, np.pi + 1e-4),  # series, smoothest published fit
        (0.2207, 28.0, 1.5, 0.05, 0.0, 0.04, np.pi),  # blend (ĝ ≈ 18.4)
        (0.7, 28.0, 1.5, 0.5, 0.0, 0.55, np.pi + 0.02),  # rough
        (2.11, 10.0, 7.0, 1.0, 0.2, 0.7, 2.0),  # rough, large η
        (8.74, 3.97, 1.2, 1.3, 0.0, 1.1, 1.0),  # rough, steep slopes, K ≠ 0 (σ < σ0)
        (0.7, 28.0, 1.5, 0.0, 0.0, 0.05, 0.0),  # rough, θi = 0
        (0.05, 4.0, 1.5, 0.0, 0.0, 0.01, 1.0),  # series, θi = 0
        (0.5, 5.0, 1.5, 1.5691, 0.0, 1.5691, np.pi + 0.01),  # both grazing 89.9°: series (σ < σ0, small v_z)
        (3.0, 5.0, 1.5, 1.5691, 0.0, 1.5691, np.pi + 0.01),  # both grazing 89.9°: series even for σ0 = 3
        (8.0, 10.0, 1.5, 1.5691, 0.0, 1.0, np.pi),  # one grazing 89.9°, rough
    ]
)


def test_jvp_matches_finite_differences():
    x = FD_POINTS[:, :3]
    wi, wo = _sph(FD_POINTS[:, 3], FD_POINTS[:, 4]), _sph(FD_POINTS[:, 5], FD_POINTS[:, 6])
    ghat = regime(x[:, 0], x[:, 1], wi, wo)
    assert np.all((ghat < 17.9) | ((ghat > 18.1) & (ghat < 18.9)) | (ghat > 19.1))
    assert np.sum(ghat <= 18) >= 3 and np.sum((ghat > 18) & (ghat <= 19)) >= 1 and np.sum(ghat > 19) >= 3
    jac = jvp3(*x.T, wi, wo)  # (3 params, n, 3 channels)
    assert np.all(np.isfinite(jac))
    f0 = ev(*x.T, wi, wo)
    assert np.all(f0 > 1e-6)
    # all ±h evaluations in one batch
    rel_h = 1e-5
    xs, ws_i, ws_o = [], [], []
    for k in range(3):
        for sign in (1.0, -1.0):
            xk = x.copy()
            xk[:, k] *= 1.0 + sign * rel_h
            xs.append(xk)
            ws_i.append(wi)
            ws_o.append(wo)
    fs = ev(*np.concatenate(xs).T, np.concatenate(ws_i), np.concatenate(ws_o)).reshape(3, 2, len(x), 3)
    fd = (fs[:, 0] - fs[:, 1]) / (2.0 * rel_h * x.T[:, :, None])
    err = np.abs(jac - fd) / (np.abs(fd) + 1e-8 * f0[None] / x.T[:, :, None])
    assert err.max() < 1e-5, err.max(axis=(0, 2))


def test_jvp_finite_everywhere():
    """θ = 0, wi = wo, grazing, z = 1e-30, at/below the horizon, both regimes, η = 1: finite tangents."""
    wi = np.repeat(_HORIZON_DIRS, len(_HORIZON_DIRS), axis=0)
    wo = np.tile(_HORIZON_DIRS, (len(_HORIZON_DIRS), 1))
    swi, swo = special_pairs()
    wi, wo = np.concatenate([wi, swi]), np.concatenate([wo, swo])
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    sets = list(PARAM_SETS.values()) + [(0.2207, 28.0, 1.0), (0.001, 0.5, 1.0), (20.0, 300.0, 30.0)]
    n = len(wi)
    x = np.repeat(np.array(sets), n, axis=0)
    jac = jvp3(*x.T, np.tile(wi, (len(sets), 1)), np.tile(wo, (len(sets), 1)))
    assert np.all(np.isfinite(jac))
    assert np.all(jac[:, ~np.tile(up, len(sets))] == 0.0)
    assert np.any(jac != 0.0)


def test_batch_shapes_and_chunking(monkeypatch):
    """Broadcast (..., 3) batches, per-pair params, the blocked path (> BLOCK pairs, `lax.map`) and several
    series chunks per block (> CHUNK series pairs) agree with small unblocked evaluations, in value and in
    forward-mode tangents."""
    monkeypatch.setattr(he, "BLOCK", 1000)  # 2400 pairs: 3 blocks, the last one padded
    monkeypatch.setattr(he, "CHUNK", 128)  # up to 8 chunks of series pairs per block
    rng = np.random.default_rng(11)
    wi = _sph(np.arccos(rng.random((40, 1))), 2 * np.pi * rng.random((40, 1)))  # (40, 1, 3)
    wo = _sph(np.arccos(rng.random((1, 60))), 2 * np.pi * rng.random((1, 60)))  # (1, 60, 3)
    sig = np.full((40, 60), 0.7)
    sig[:, ::2] = 0.1  # per-pair σ0 spanning both regimes
    tau, eta = 28.0, 1.5
    # fresh functions, so that they are traced with the patched sizes
    f = jax.jit(lambda s, a, b: he.he_dd(s, tau, eta, a, b))(jnp.asarray(sig), jnp.asarray(wi), jnp.asarray(wo))
    dt = jax.jit(
        lambda s: jax.jvp(lambda q: he.he_dd(q, tau, eta, jnp.asarray(wi), jnp.asarray(wo)), (s,), (jnp.ones_like(s),))[
            1
        ]
    )(jnp.asarray(sig))
    assert f.shape == (40, 60, 3) and dt.shape == (40, 60, 3)
    monkeypatch.undo()
    wi_b, wo_b = np.broadcast_to(wi, (40, 60, 3)).reshape(-1, 3), np.broadcast_to(wo, (40, 60, 3)).reshape(-1, 3)
    # reference: unblocked evaluations, 256 pairs at a time
    parts = [(sig.ravel()[k : k + 256], tau, eta, wi_b[k : k + 256], wo_b[k : k + 256]) for k in range(0, 2400, 256)]
    np.testing.assert_allclose(
        np.asarray(f).reshape(-1, 3), np.concatenate([ev(*a) for a in parts]), rtol=1e-11, atol=1e-300
    )
    np.testing.assert_allclose(
        np.asarray(dt).reshape(-1, 3), np.concatenate([jvp3(*a)[0] for a in parts]), rtol=1e-10, atol=1e-300
    )


# --------------------------------------------------------------------------------------------------------------
# The prepared lobe (he.prepare + he.lobe_prepared: per-pair geometry once, hand-written partials, truncated
# series) against a frozen copy of the previous implementation (closed-form factors as in he.py before the
# prepared geometry, every pair through all 64 series terms with BBM's stop as a mask, tangents by JAX AD)
# --------------------------------------------------------------------------------------------------------------

_A_MAX, _COS_FLOOR = 30.0, 1e-100


def _old_arg_a(sigma0, tau, cos_t):
    sin_t = jnp.sqrt(jnp.maximum(0.0, 1.0 - cos_t * cos_t))
    ok = 2.0 * sigma0 * sin_t * _A_MAX > tau * cos_t
    den = jnp.where(ok, 2.0 * sigma0 * sin_t, 1.0)
    a = jnp.where(ok, tau * cos_t / den, _A_MAX)
    return a, ok, jnp.where(ok, sin_t, 0.0) / cos_t


def _old_s1(sigma0, tau, cos_t):
    a, ok, _ = _old_arg_a(sigma0, tau, cos_t)
    q = 2.0 * math.sqrt(math.pi) * a * (1.0 - 0.5 * jax.scipy.special.erfc(a))
    return jnp.where(ok & (sigma0 >= EPS), q / (q + jnp.exp(-a * a)), 1.0)


def _old_sigma(sigma0, tau, ci, co):
    def k(c):
        a, ok, tan_t = _old_arg_a(sigma0, tau, c)
        return jnp.where(ok, tan_t * jax.scipy.special.erfc(a), 0.0)

    f0 = (k(ci) + k(co)) / math.sqrt(8.0 * math.pi)
    big = f0 > 1.0
    x = jnp.where(big, jnp.sqrt(2.0 * jnp.log(jnp.where(big, f0, 2.0))), f0)
    x = jax.lax.fori_loop(0, 4, lambda _, x: x - (x - f0 * jnp.exp(-0.5 * x * x)) / (1.0 + x * x), x)
    return jnp.where(sigma0 > EPS, sigma0 / jnp.sqrt(1.0 + x * x), 0.0)


def _old_fresnel(eta, c):
    e2m1 = (eta - 1.0) * (eta + 1.0)
    gpc = jnp.sqrt(jnp.maximum(0.0, e2m1 + c * c)) + c
    gmc = e2m1 / gpc
    r1, r2 = gmc / gpc, (c * gpc - 1.0) / (c * gmc + 1.0)
    return jnp.maximum(0.0, 0.5 * r1 * r1 * (1.0 + r2 * r2))


def _series_fixed(g, e):
    """The series as the first version of he.py summed it: a `fori_loop` over all 64 terms for every pair, the
    stop rule as a mask, tangents by AD through the loop."""

    def body(k, carry):
        prod, total, prev, alive = carry
        inv_m = 1.0 / (k + 1).astype(g.dtype)
        prod = prod * (g * inv_m)
        t = jnp.exp(-g - e * inv_m) * prod * inv_m
        total = total + jnp.where(alive, t, 0.0)
        tmin = jnp.minimum(jnp.minimum(t[0], t[1]), t[2])
        alive = alive & ~((tmin < EPS) & (tmin < prev))
        return prod, total, tmin, alive

    init = (jnp.ones_like(g), jnp.zeros_like(g), jnp.zeros_like(g[0]), jnp.ones(g.shape[1:], bool))
    return jax.lax.fori_loop(0, 64, body, init)[1]


def old_he_dd(sigma0, tau, eta, wi, wo):
    """The previous implementation of he.he_dd on flat batches (n, 3), params scalars or (n,)."""
    up = (wi[:, 2] > 0.0) & (wo[:, 2] > 0.0)
    zhat = jnp.array([0.0, 0.0, 1.0])
    wi, wo = jnp.where(up[:, None], wi, zhat), jnp.where(up[:, None], wo, zhat)
    wi, wo = (w.at[:, 2].set(jnp.maximum(w[:, 2], _COS_FLOOR)) for w in (wi, wo))
    ci, co = wi[:, 2], wo[:, 2]
    v = wi + wo
    v2 = jnp.sum(v * v, axis=-1)
    sigma = _old_sigma(sigma0, tau, ci, co)
    gfac = (v2 / v[:, 2]) ** 2
    f = _old_fresnel(eta, 0.5 * jnp.sqrt(v2)) * _old_s1(sigma0, tau, ci) * _old_s1(sigma0, tau, co) * gfac
    f = f / (jnp.pi * ci * co)
    lam = jnp.asarray(LAM)[:, None]
    k_tau = (jnp.pi * tau / lam) ** 2
    g = (2.0 * jnp.pi * sigma * v[:, 2] / lam) ** 2
    e = k_tau * (v[:, 0] ** 2 + v[:, 1] ** 2)
    g, e = jnp.broadcast_arrays(g, e)
    ghat = jnp.min(g, axis=0)
    rough = ghat > 18.0
    w = jnp.clip(ghat - 18.0, 0.0, 1.0)
    g_r = jnp.where(rough, g, 1.0)
    r = jnp.where(rough, jnp.exp(-e / g_r) / g_r, 0.0)
    smooth = ghat <= 19.0
    t = _series_fixed(jnp.where(smooth, g, 0.0), jnp.where(smooth, e, 0.0))
    d = 0.25 * k_tau * ((1.0 - w) * t + w * r)
    return jnp.where(up[:, None], f[:, None] * d.T, 0.0)


def _jvp3_of(fn):
    """jit(params per pair (or scalars), wi, wo -> (f, (∂f/∂σ0, ∂f/∂τ, ∂f/∂η) stacked)), forward mode."""

    def run(s, t, e, wi, wo):
        f = lambda s, t, e: fn(s, t, e, wi, wo)
        one, zero = jnp.ones_like(s), jnp.zeros_like(s)
        basis = [(one, zero, zero), (zero, one, zero), (zero, zero, one)]
        return f(s, t, e), jnp.stack([jax.jvp(f, (s, t, e), b)[1] for b in basis])

    return jax.jit(run)


def _prepared(s, t, e, wi, wo):
    return he.lobe_prepared({"sigma": s, "tau": t, "eta": e}, he.prepare(wi, wo))


# Parameter points across the bounds (σ0 ∈ [0.001, 20], τ ∈ [0.5, 300], η ∈ [1, 30]): the corners, the
# published extremes and every regime
BOUND_POINTS = np.array(
    [(s, t, e) for s in (0.001, 20.0) for t in (0.5, 300.0) for e in (1.0001, 30.0)]
    + list(PARAM_SETS.values())
    + [(0.2207, 28.0, 1.0), (1.0, 10.0, 1.5), (0.05, 28.0, 1.5), (0.12, 103.0, 2.5), (0.3, 1.0, 4.0)]
)


def _compare_to_old(x, wi, wo, series_min=5000):
    """New (prepared) vs old lobe and tangents on per-pair params x (n, 3): value to 1e-10 relative except that
    the new one may be 0 where the old one is below he.TRUNC; tangents to 1e-10 of their scale, which is
    max(|∂f/∂p|, |f|/p), except where the value is below TRUNC (there both are below the tangent bound)."""
    args = (*(jnp.asarray(c) for c in x.T), jnp.asarray(wi), jnp.asarray(wo))
    f_new, j_new = (np.asarray(a) for a in _jvp3_of(_prepared)(*args))
    f_old, j_old = (np.asarray(a) for a in _jvp3_of(old_he_dd)(*args))
    ghat = regime(x[:, 0], x[:, 1], wi, wo)
    assert np.sum(ghat <= 18.0) > series_min and np.sum(ghat > 19.0) > series_min
    assert np.sum((ghat > 18) & (ghat <= 19)) > 10
    # values below TRUNC may be 0, and in the blend zone the series part may be (the rough part remains)
    truncated = np.abs(f_new - f_old) > 1e-10 * np.abs(f_old) + 1e-200
    assert np.all(np.abs(f_new - f_old)[truncated] < he.TRUNC)
    _assert_close(f_new, f_old, rtol=1e-10, atol=he.TRUNC)
    assert np.all(np.isfinite(j_new))
    scale = np.maximum(np.abs(j_old), np.abs(f_old)[None] / x.T[:, :, None])
    live = np.abs(f_old)[None] >= he.TRUNC
    err = np.where(live, np.abs(j_new - j_old) / np.where(scale > 0, scale, 1.0), 0.0)
    assert err.max() < 1e-10, err.max(axis=(1, 2))
    tiny = ~np.broadcast_to(live, j_old.shape)
    assert np.all(np.abs(j_new - j_old)[tiny] <= 1e-20), np.abs(j_new - j_old)[tiny].max()
    return truncated.mean()


def test_prepared_matches_previous_implementation_random():
    """Random and near-mirror pairs plus the special pairs, every point of BOUND_POINTS, one batch of per-pair
    params (> BLOCK pairs, so through the blocked path too)."""
    rng = np.random.default_rng(2024)
    wi, wo = sample_pairs(rng, 500, 500)
    swi, swo = special_pairs()
    wi, wo = np.concatenate([swi, wi]), np.concatenate([swo, wo])
    n = len(wi)
    x = np.repeat(BOUND_POINTS, n, axis=0)
    wi_all, wo_all = np.tile(wi, (len(BOUND_POINTS), 1)), np.tile(wo, (len(BOUND_POINTS), 1))
    assert len(x) > he.BLOCK
    _compare_to_old(x, wi_all, wo_all)


def test_prepared_matches_previous_implementation_standard_set():
    """The standard measurement set's bins (every 61st, ~15k, in MERL order) at every point of BOUND_POINTS, with
    scalar params, as the fitter evaluates the lobe (one prepared geometry, jacfwd over the shape params)."""
    from brdffit.measure import measurement_set

    mset = measurement_set(1)
    wi, wo = np.asarray(mset.wi)[::61], np.asarray(mset.wo)[::61]
    geom = he.prepare(jnp.asarray(wi), jnp.asarray(wo))

    @jax.jit
    def new(p, geom):
        fn = lambda q: he.lobe_prepared({"sigma": q[0], "tau": q[1], "eta": q[2]}, geom)
        return fn(p), jax.jacfwd(fn)(p)

    @jax.jit
    def old(p):
        fn = lambda q: old_he_dd(q[0], q[1], q[2], jnp.asarray(wi), jnp.asarray(wo))
        return fn(p), jax.jacfwd(fn)(p)

    n_trunc = 0
    for p in BOUND_POINTS:
        p = jnp.asarray(p)
        (f_new, j_new), (f_old, j_old) = new(p, geom), old(p)
        f_new, j_new, f_old, j_old = (np.asarray(a) for a in (f_new, j_new, f_old, j_old))
        truncated = np.abs(f_new - f_old) > 1e-10 * np.abs(f_old) + 1e-200
        n_trunc += truncated.sum()
        _assert_close(f_new, f_old, rtol=1e-10, atol=he.TRUNC)
        scale = np.maximum(np.abs(j_old), np.abs(f_old)[..., None] / np.asarray(p))
        live = (np.abs(f_old) >= he.TRUNC)[..., None]
        err = np.where(live, np.abs(j_new - j_old) / np.where(scale > 0, scale, 1.0), 0.0)
        assert err.max() < 1e-10, (p, err.max())
        assert np.all(np.abs(j_new - j_old)[~np.broadcast_to(live, j_old.shape)] <= 1e-20)
    assert n_trunc > 0  # the truncation does act on these sets


def test_truncation_bound_holds():
    """exp(he._series_bound) bounds the series part of the lobe (the previous implementation's value) in every
    pair and channel where the series is used, so truncating below TRUNC errs by less than TRUNC."""
    rng = np.random.default_rng(3)
    wi, wo = sample_pairs(rng, 300, 300)
    cases = [(0.01, 28.0, 1.26, True), (0.05, 4.0, 1.5, False), (0.15, 300.0, 30.0, True), (0.2, 0.5, 2.0, False)]
    for sigma0, tau, eta, prunes in cases:
        ghat = regime(sigma0, tau, wi, wo)
        pure = ghat <= 18.0
        f_old = np.asarray(old_he_dd(sigma0, tau, eta, jnp.asarray(wi), jnp.asarray(wo)))
        geom = he.prepare(jnp.asarray(wi), jnp.asarray(wo))
        flat = jax.tree_util.tree_map(lambda a: a.reshape(-1)[: len(wi)], geom)
        e = (np.pi * tau / np.asarray(LAM)[:, None]) ** 2 * np.asarray(flat.vxy2)
        bound = np.exp(np.asarray(he._series_bound(flat, tau, jnp.asarray(e)))).T  # (n, 3)
        assert np.all(f_old[pure] <= bound[pure] * (1 + 1e-12)), (sigma0, tau)
        assert np.any(bound[pure] < he.TRUNC) == prunes  # it prunes the narrow lobes (large τ)


def test_early_stop_cuts_the_short_wavelengths_within_the_published_bound(monkeypatch):
    """BBM's early stop tests the smallest channel's term (red), so it cuts green and blue short: against the
    full 64 terms (ε = 0) blue is cut by up to ~1e-4 of its peak, within HE_MODEL.md §8.5's 2e-4, and red only by
    rounding (docs/models.md, "The early stop makes He piecewise smooth")."""
    import brdffit.models.he_series as hs
    from brdffit.measure import measurement_set

    mset = measurement_set(1)
    wi, wo = jnp.asarray(mset.wi[::7]), jnp.asarray(mset.wo[::7])

    def lobe(p):  # a fresh jit: the series reads hs.EPS when it is traced
        return np.asarray(jax.jit(lambda q: he.he_dd(q[0], q[1], q[2], wi, wo))(jnp.asarray(p)))

    points = [(0.6, 0.33, 1.5), (0.7, 28.0, 1.5)]
    stopped = [lobe(p) for p in points]
    monkeypatch.setattr(hs, "EPS", 0.0)
    full = [lobe(p) for p in points]
    for p, f, g in zip(points, stopped, full, strict=True):
        cut = np.abs(f - g).max(axis=0) / np.abs(g).max(axis=0)  # per channel, of its peak
        assert cut[0] < 1e-13 and cut[1] < 1e-7 and cut[2] < 2e-4, (p, cut)
        assert np.all(f <= g * (1 + 1e-13) + 1e-300), p  # the terms are positive: a cut sum is never above
        if p[1] == 28.0:
            assert cut[2] > 1e-6, (p, cut)  # the cut does act (blue, τ = 28)


def test_prepared_geometry_is_a_constant():
    """lobe_prepared differentiates in the shape params only; a tangent on the geometry raises."""
    wi, wo = special_pairs()
    geom = he.prepare(jnp.asarray(wi), jnp.asarray(wo))
    shape = {"sigma": 0.5, "tau": 10.0, "eta": 1.5}
    with pytest.raises(NotImplementedError):
        jax.jvp(lambda g: he.lobe_prepared(shape, g), (geom,), (jax.tree_util.tree_map(jnp.ones_like, geom),))
    np.testing.assert_array_equal(
        np.asarray(he.lobe_prepared(shape, geom)), np.asarray(he.lobe(shape, jnp.asarray(wi), jnp.asarray(wo)))
    )


def test_jvp_under_vmap_and_reverse_mode():
    """The fitter vmaps the lobe and its JVPs over starts/materials: forward-mode tangents under vmap over two
    parameter sets (one series, one rough) are finite and equal the unbatched ones; reverse mode works too."""
    rng = np.random.default_rng(5)
    wi, wo = sample_pairs(rng, 100, 100)
    swi, swo = special_pairs()
    wi, wo = np.concatenate([swi, wi]), np.concatenate([swo, wo])
    p = np.array([[0.05, 28.0, 1.5], [1.0, 10.0, 1.5]])
    basis = jnp.eye(3)

    def tangents(q, a, b):
        f = lambda q: he.he_dd(q[0], q[1], q[2], a, b)
        return jnp.stack([jax.jvp(f, (q,), (basis[k],))[1] for k in range(3)])

    batched = np.asarray(jax.jit(jax.vmap(tangents, (0, None, None)))(jnp.asarray(p), jnp.asarray(wi), jnp.asarray(wo)))
    assert batched.shape == (2, 3, len(wi), 3) and np.all(np.isfinite(batched))
    for i in range(2):
        one = jvp3(*p[i], wi, wo)  # per-pair params, the module's jitted forward mode
        np.testing.assert_allclose(batched[i], one, rtol=1e-12, atol=1e-12 * np.abs(one).max())
        assert np.abs(one).max() > 0.0
    weights = rng.random((len(wi), 3))
    loss = lambda q: jnp.sum(jnp.asarray(weights) * he.he_dd(q[0], q[1], q[2], jnp.asarray(wi), jnp.asarray(wo)))
    grad = np.asarray(jax.jit(jax.grad(loss))(jnp.asarray(p[1])))
    np.testing.assert_allclose(grad, np.einsum("kic,ic->k", batched[1], weights), rtol=1e-10)


def test_one_pair_under_vmap_is_the_array_lobe():
    """The renderer shades one ray at a time under vmap: `he_dd` of a single pair has a batching rule that
    evaluates the vmapped batch as one array call (so the series is packed across the batch). Values, float32 as
    the renderer traces it, forward and reverse derivatives of a single pair, and a vmap over params and over
    directions all equal the array evaluation."""
    rng = np.random.default_rng(9)
    wi, wo = sample_pairs(rng, 150, 150)
    swi, swo = special_pairs()
    wi, wo = jnp.asarray(np.concatenate([swi, wi])), jnp.asarray(np.concatenate([swo, wo]))
    lobe = lambda q, a, b: he.he_dd(q[0], q[1], q[2], a, b)
    on_arrays, per_ray = jax.jit(lobe), jax.jit(jax.vmap(lobe, (None, 0, 0)))  # one compilation each for every q
    for q in ((0.05, 28.0, 1.5), (1.07, 0.62, 7.8), (0.3, 5.2, 4.1)):  # series, rough (chalk's fit), mixed
        q = jnp.asarray(q)
        arrays = np.asarray(on_arrays(q, wi, wo))
        np.testing.assert_allclose(np.asarray(per_ray(q, wi, wo)), arrays, rtol=1e-13, atol=0)  # fusion may round
        assert np.any(arrays > 0)
    with jax.enable_x64(False):  # as the renderer traces it
        q, a32, b32 = (jnp.asarray(x, jnp.float32) for x in ((0.3, 5.2, 4.1), wi, wo))
        f32 = np.asarray(jax.jit(jax.vmap(lobe, (None, 0, 0)))(q, a32, b32))
        assert f32.dtype == np.float32
        np.testing.assert_allclose(f32, np.asarray(jax.jit(lobe)(q, a32, b32)), rtol=1e-5, atol=1e-30)
    one = lambda s, a, b: he.he_dd(s, 3.0, 1.5, a, b)

    @jax.jit
    def derivatives(a, b):  # per ray (reverse, forward) and on arrays (forward)
        grads = jax.vmap(jax.grad(lambda s, a, b: jnp.sum(one(s, a, b))), (None, 0, 0))(0.18, a, b)
        fwd = jax.vmap(lambda a, b: jax.jvp(lambda s: one(s, a, b), (0.18,), (1.0,))[1])(a, b)
        return grads, fwd, jax.jvp(lambda s: one(s, a, b), (0.18,), (1.0,))[1]

    grads, fwd, ref = (np.asarray(x) for x in derivatives(wi[:20], wo[:20]))
    np.testing.assert_allclose(fwd, ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(grads, ref.sum(-1), rtol=1e-12, atol=1e-14)
    sig = jnp.array([0.05, 0.3, 1.07])
    by_param = jax.jit(jax.vmap(lambda s: one(s, wi[0], wo[0])))(sig)
    np.testing.assert_allclose(np.asarray(by_param), np.asarray(jax.jit(one)(sig, wi[0], wo[0])), rtol=1e-13)
    with pytest.raises(NotImplementedError, match="directions"):
        jax.jvp(lambda a: one(0.18, a, wo[0]), (wi[0],), (wi[0],))
