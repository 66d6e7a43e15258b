"""MERL .binary tables (Matusik et al. 2003): round trips, lookups, invalid bins, corrupt files, export."""

import functools

import jax.numpy as jnp
import numpy as np
import pytest

from brdffit.data.merl import (
    FILE_BYTES,
    SCALE,
    SHAPE,
    MerlTable,
    lookup,
    merl_material,
    model_to_merl,
    read_merl,
    write_merl,
)
from brdffit.errors import DataError
from brdffit.geometry import half_diff_to_io
from brdffit.measure import measurement_set
from brdffit.merl_grid import DIMS, N_BINS, bin_centre_angles, bin_index, bin_index_angles, flat_index
from brdffit.metrics import ngan_error
from brdffit.models import KD, Model, Param


def known_values():
    """A smooth, channel-distinct function of the bin-centre angles, (3, 90, 90, 180)."""
    th, td, pd = np.meshgrid(*bin_centre_angles(), indexing="ij")
    return np.stack([np.cos(th) + 0.1 * np.sin(pd), np.exp(-td) / 3, th * td + pd / 7])


@functools.cache
def index_table():
    """raw = flat index (+ 0.25 in G, + 0.5 in B), so a lookup tells which bin it hit."""
    idx = np.arange(N_BINS, dtype=np.float64).reshape(DIMS)
    return MerlTable(np.stack([idx, idx + 0.25, idx + 0.5]))


def hit(table, wi, wo):
    return np.asarray(lookup(table, jnp.asarray(wi), jnp.asarray(wo))[..., 0] / SCALE[0]).round().astype(int)


# ------------------------------------------------------------------------------------------------ round trip
def test_round_trip_from_function_is_bit_identical(tmp_path):
    v = known_values()
    table = MerlTable.from_values(v, name="known")
    # stored values are the file-representable neighbours of v (within 1 ulp)
    np.testing.assert_allclose(table.values, v, rtol=3e-16, atol=0)
    path = write_merl(tmp_path / "known.binary", table)
    assert path.stat().st_size == FILE_BYTES == 12 + 3 * 90 * 90 * 180 * 8
    back = read_merl(path)
    assert back.name == "known"
    assert np.array_equal(back.raw, table.raw)
    assert np.array_equal(back.values, table.values)  # bit-identical, not approximately
    # and the file itself round-trips byte for byte
    again = write_merl(tmp_path / "again.binary", back)
    assert again.read_bytes() == path.read_bytes()


def test_round_trip_of_raw_file_numbers_is_exact(tmp_path):
    # r·s/s is not always r: a table keeps the file's numbers, so file -> table -> file changes nothing
    rng = np.random.default_rng(0)
    raw = rng.uniform(0, 3000, SHAPE)
    raw[0, 0, 0, :5] = -1.0
    header = np.asarray(DIMS, "<i4").tobytes()
    (tmp_path / "a.binary").write_bytes(header + raw.astype("<f8").tobytes())
    t = read_merl(tmp_path / "a.binary")
    assert np.array_equal(t.raw, raw)
    assert np.array_equal(t.values, raw * SCALE[:, None, None, None])
    write_merl(tmp_path / "b.binary", t)
    assert (tmp_path / "b.binary").read_bytes() == (tmp_path / "a.binary").read_bytes()
    # channel order R, G, B and scale factors 1/1500, 1.15/1500, 1.66/1500
    assert t.values[1, 3, 4, 5] == raw[1, 3, 4, 5] * (1.15 / 1500)
    assert t.values[2, 3, 4, 5] == raw[2, 3, 4, 5] * (1.66 / 1500)


def test_table_arrays_are_read_only():
    t = index_table()
    with pytest.raises(ValueError):
        t.raw[0, 0, 0, 0] = 1.0
    with pytest.raises(ValueError):
        t.values[0, 0, 0, 0] = 1.0


# --------------------------------------------------------------------------------------------------- lookups
EDGE = 1e-9


@pytest.mark.parametrize(
    ("theta_h", "theta_d", "phi_d", "bins"),
    [
        (0.0, 0.0, 0.0, (0, 0, 0)),  # every axis at its lower edge
        (np.pi / 2 - EDGE, np.pi / 2 - EDGE, np.pi - EDGE, (89, 89, 179)),  # just below the upper edges
        (np.pi / 2 + 0.3, np.pi / 2 + 0.3, 0.5, (89, 89, 28)),  # beyond the range: clamped
        (((10 + 1e-6) / 90) ** 2 * np.pi / 2, 0.3, 0.1, (10, 17, 5)),  # θh just above edge 10 (sqrt spacing)
        (((10 - 1e-6) / 90) ** 2 * np.pi / 2, 0.3, 0.1, (9, 17, 5)),  # θh just below edge 10
        (0.2, np.pi / 4 + EDGE, 0.1, (32, 45, 5)),  # θd just above 45°
        (0.2, np.pi / 4 - EDGE, 0.1, (32, 44, 5)),  # θd just below 45°
        (0.2, 0.3, EDGE, (32, 17, 0)),  # φd just above 0
        (0.2, 0.3, np.pi, (32, 17, 0)),  # φd = π folds to 0
        (0.2, 0.3, -EDGE, (32, 17, 179)),  # negative φd folds to just below π
        (0.2, 0.3, -0.1, (32, 17, 174)),  # (π − 0.1)/π·180 = 174.27
        (0.2, 0.3, -np.pi / 2 - 0.01, (32, 17, 89)),  # −π/2 − 0.01 ≡ π/2 − 0.01
        (0.2, 0.3, 1.5 * np.pi + 0.01, (32, 17, 90)),  # 3π/2 + 0.01 ≡ π/2 + 0.01
    ],
)
def test_bin_index_of_angles(theta_h, theta_d, phi_d, bins):
    assert int(bin_index_angles(np.float64(theta_h), np.float64(theta_d), np.float64(phi_d))) == flat_index(
        *bins
    )
    assert int(
        bin_index_angles(jnp.float64(theta_h), jnp.float64(theta_d), jnp.float64(phi_d))
    ) == flat_index(*bins)


@pytest.mark.parametrize(
    ("theta_h", "theta_d", "phi_d", "bins"),
    [
        (0.0, 0.0, 0.0, (0, 0, 0)),  # normal incidence, mirror direction
        (1e-6, 0.3, 0.1, (0, 17, 5)),  # θh ≈ 0
        (
            ((89.5 / 90) ** 2) * np.pi / 2,
            0.004,
            np.pi / 2 + 0.01,
            (89, 0, 90),
        ),  # θh in the last bin (grazing h)
        (0.2, np.pi / 2 - 0.004, np.pi / 2 + 0.01, (32, 89, 90)),  # θd in the last bin
        (0.2, 0.3, 0.01, (32, 17, 0)),  # φd near 0
        (0.2, 0.3, np.pi - 0.01, (32, 17, 179)),  # φd near π
        (0.2, 0.3, -0.3, (32, 17, 162)),  # negative φd folded by reciprocity: (π − 0.3)/π·180 = 162.8
    ],
)
def test_lookup_of_directions_lands_in_the_right_bin(theta_h, theta_d, phi_d, bins):
    t = index_table()
    for phi_h in (0.0, 1.1, -2.5):  # isotropy: rotating the pair about the normal keeps the bin
        wi, wo = half_diff_to_io(
            jnp.float64(theta_h), jnp.float64(phi_h), jnp.float64(theta_d), jnp.float64(phi_d)
        )
        assert wi[2] > 0 and wo[2] > 0
        assert hit(t, wi, wo) == flat_index(*bins)
        assert int(bin_index(wi, wo)) == flat_index(*bins)


def test_lookup_is_reciprocal_channel_ordered_and_zero_below_horizon():
    t = index_table()
    rng = np.random.default_rng(1)
    v = rng.normal(size=(2, 500, 3))
    v[..., 2] = np.abs(v[..., 2])
    wi, wo = (jnp.asarray(x / np.linalg.norm(x, axis=-1, keepdims=True)) for x in v)
    f = np.asarray(lookup(t, wi, wo))
    assert np.array_equal(f, np.asarray(lookup(t, wo, wi)))  # φd and φd + π share a bin
    idx = f[:, 0] / SCALE[0]
    np.testing.assert_allclose(f[:, 1] / SCALE[1], idx + 0.25, rtol=1e-12)
    np.testing.assert_allclose(f[:, 2] / SCALE[2], idx + 0.5, rtol=1e-12)
    below = wo.at[:, 2].multiply(-1.0)
    assert np.all(np.asarray(lookup(t, wi, below)) == 0.0)


def test_set_index_matches_lookup_of_its_directions():
    m = measurement_set(2)
    assert np.array_equal(np.asarray(bin_index(m.wi, m.wo)), np.asarray(m.index))


# ---------------------------------------------------------------------------------------------- invalid bins
def test_negative_and_nan_bins_are_invalid_and_dropped(tmp_path):
    v = known_values()
    raw = MerlTable.from_values(v).raw.copy()
    neg = (10, 20, 30)  # MERL's mark: a negative number, here in one channel only
    nan = (12, 22, 32)  # NaN in a file: treated the same way (invalid, dropped)
    raw[1][neg] = -1.0
    raw[:, nan[0], nan[1], nan[2]] = np.nan
    write_merl(tmp_path / "holes.binary", MerlTable(raw))
    t = read_merl(tmp_path / "holes.binary")
    assert np.isnan(t.raw[0][nan]) and t.raw[1][neg] == -1.0  # the file's numbers are kept as they are
    assert not t.valid[neg] and not t.valid[nan] and t.valid.sum() == N_BINS - 2
    assert np.all(np.isnan(t.masked()[:, neg[0], neg[1], neg[2]]))  # all three channels
    for ih, jd, kp in (neg, nan):
        th, td, pd = (a[i] for a, i in zip(bin_centre_angles(), (ih, jd, kp), strict=True))
        wi, wo = half_diff_to_io(jnp.float64(th), 0.0, jnp.float64(td), jnp.float64(pd))
        assert np.all(np.isnan(np.asarray(lookup(t, wi, wo))))

    # a material's samples carry NaN there, and the Ngan error drops those bins rather than propagating NaN
    mat = merl_material(tmp_path / "holes.binary")
    m = measurement_set(2)  # holds bins with even indices only
    data = mat.sample(m)
    bad = np.isin(np.asarray(m.index), [flat_index(*neg), flat_index(*nan)])
    assert bad.sum() == 2 and np.all(np.isnan(np.asarray(data)[bad]))
    model = jnp.asarray(t.values.reshape(3, -1).T)[m.index] * 1.1
    e = float(ngan_error(model, data, m))
    assert np.isfinite(e)
    sub = m._replace(**{k: getattr(m, k)[~bad] for k in m._fields if getattr(m, k) is not None})  # phi_h: None
    np.testing.assert_allclose(e, float(ngan_error(model[~bad], data[~bad], sub)), rtol=1e-12)


# ------------------------------------------------------------------------------------------------ bad files
def _valid_bytes():
    return np.asarray(DIMS, "<i4").tobytes() + np.zeros(3 * N_BINS, "<f8").tobytes()


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("empty.binary", b"", "empty file"),
        ("short.binary", b"\x00\x01\x02", "truncated header"),
        ("truncated.binary", _valid_bytes()[: FILE_BYTES // 2], "truncated"),
        ("oversized.binary", _valid_bytes() + b"\x00" * 8, "wrong size"),
        (
            "dims.binary",
            np.asarray((90, 90, 360), "<i4").tobytes() + b"\x00" * (3 * N_BINS * 8),
            "wrong header dims",
        ),
        ("text.binary", b"this is a text file, not a BRDF\n" * 100, "not a MERL file (it starts with text)"),
        (
            "random.binary",
            np.random.default_rng(7).integers(0, 256, 5000, dtype=np.uint8).tobytes(),
            "not a MERL file (header",
        ),
    ],
)
def test_corrupt_files_are_refused_with_a_clear_message(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(DataError) as err:
        read_merl(path)
    text = str(err.value)
    assert name in text and message in text
    assert "expected" in text
    with pytest.raises(DataError, match=message.split(" (")[0]):
        merl_material(path)  # the cheap header check gives the same message


def test_specific_size_messages(tmp_path):
    (tmp_path / "t.binary").write_bytes(_valid_bytes()[:1000])
    with pytest.raises(DataError, match=r"t\.binary: truncated: 1000 bytes, expected 34992012"):
        read_merl(tmp_path / "t.binary")
    with pytest.raises(DataError, match=r"wrong header dims \(90, 90, 360\); expected \(90, 90, 180\)"):
        (tmp_path / "d.binary").write_bytes(np.asarray((90, 90, 360), "<i4").tobytes())
        read_merl(tmp_path / "d.binary")
    with pytest.raises(DataError, match=r"missing\.binary: cannot read"):
        read_merl(tmp_path / "missing.binary")


def test_wrong_table_shape_is_refused():
    with pytest.raises(DataError, match=r"shape \(3, 90, 90, 90\), expected \(3, 90, 90, 180\)"):
        MerlTable.from_values(np.zeros((3, 90, 90, 90)))


# ----------------------------------------------------------------------------------------------- model export
def _test_model():
    """A non-symmetric test model (not registered): f = kd/π · (1 + wi.x, 2 + wo.y, 3 + wi.z·wo.z)."""

    def f(p, wi, wo):
        lobe = jnp.stack([1 + wi[..., 0], 2 + wo[..., 1], 3 + wi[..., 2] * wo[..., 2]], axis=-1)
        return p["kd"] / jnp.pi * lobe * (wi[..., 2:] > 0) * (wo[..., 2:] > 0)

    return Model("export-test", (KD, Param("unused", 0, 1, 0.5)), f)


def test_model_to_merl_resamples_at_bin_centres(tmp_path):
    model = _test_model()
    t = model_to_merl(model, {"kd": [0.3, 0.5, 0.7]}, name="export")
    m = measurement_set(3)
    expected = np.asarray(model.eval(model.params_from({"kd": [0.3, 0.5, 0.7]}), m.wi, m.wo))
    np.testing.assert_allclose(np.asarray(t.at(m.index)), expected, rtol=1e-14)
    # a pair with a direction below the horizon is stored as invalid (negative, MERL's mark)
    assert not t.valid[89, 89, 0] and t.raw[0, 89, 89, 0] < 0
    assert t.valid.sum() > 0.6 * N_BINS
    back = read_merl(write_merl(tmp_path / "export.binary", t))
    assert np.array_equal(back.values, t.values)
