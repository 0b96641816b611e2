"""RF channel: path loss, antenna pattern, shadowing, diversity, aggregate RSS."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from channel.antenna import RadioBatch, antenna_geometry, body_antenna_layout
from channel.measurement import measure_rf
from channel.params import load_antenna, load_rf
from channel.rf import (aggregate_rss, antenna_pair_rss, diversity, neighbours, path_loss_db,
                        reference_path_loss_db, rss_db, rss_matrix)
from channel.shadowing import draw_shadowing, evolve_shadowing, spatial_correlation

RF31, RF43, ANT = load_rf("rf_table_3_1"), load_rf("rf_table_4_3"), load_antenna()


def test_reference_loss_is_friis_at_d0():
    # (4.36) with G = 1, d_o = 1 m, f = 2.4 GHz: 20 log10(4 pi / 0.1249) = 40.05 dB
    assert float(reference_path_loss_db(RF43)) == pytest.approx(40.05, abs=0.01)
    assert float(path_loss_db(1.0, RF43)) == pytest.approx(40.05, abs=0.01)


def test_rss_at_3m_table_4_3():
    # -12.22 dBW - 40.05 dB - 25 log10(3) = -64.20 dBW
    assert float(rss_db(3.0, RF43)) == pytest.approx(-12.218 - 40.046 - 25 * np.log10(3), abs=0.01)


@pytest.mark.parametrize("params", [RF31, RF43])
def test_path_loss_slope_is_10_alpha_per_decade(params):
    d = params.reference_distance_m * np.array([1.5, 15.0, 150.0])
    slope = np.diff(path_loss_db(d, params))
    np.testing.assert_allclose(slope, 10 * params.path_loss_exponent, rtol=1e-12)


def test_free_space_below_reference_distance():
    slope = np.diff(path_loss_db(np.array([0.01, 0.1]), RF31))
    assert slope[0] == pytest.approx(20.0)


def test_rss_never_exceeds_tx_power():
    assert np.all(rss_db(np.array([0.0, 1e-6, 1e-3]), RF31) <= RF31.tx_power_dbw + 1e-12)


def test_antenna_layout_matches_fig_3_4():
    pos, bore = body_antenna_layout(ANT)
    adjacent = np.linalg.norm(pos[0] - pos[1])
    assert adjacent == pytest.approx(0.24, abs=0.005)  # "~24 cm ~ 2 lambda", Section 4.3.1
    np.testing.assert_allclose(pos[0] + pos[2], 0.0, atol=1e-15)  # antennas 1, 3 opposite
    np.testing.assert_allclose(np.linalg.norm(bore, axis=1), 1.0)


def _quad_and_omni(offset, yaw=0.0):
    return RadioBatch.level(np.array([[0.0, 0.0, 0.0], offset]), ("quad4", "omni"), np.array([yaw, 0.0]))


def test_boresight_antenna_gets_peak_gain_and_opposite_the_floor():
    radios = _quad_and_omni([10.0, 0.0, 0.0])
    rss = rss_matrix(antenna_geometry(radios, ANT), RF31, ANT)
    r = rss[0, 1]  # quad receiving from the omni on its +x axis
    d = 10.0 - ANT.arm_length_m
    peak = ANT.peak_gain_dbi  # lossless pattern: peak gain = directivity
    assert r[0] == pytest.approx(float(rss_db(d, RF31)) + peak, abs=1e-4)
    assert r[2] == pytest.approx(float(rss_db(10.0 + ANT.arm_length_m, RF31)) + peak
                                 - ANT.max_attenuation_db, abs=1e-4)
    # 45 deg half-power main lobe: 3 dB down at 22.5 deg off boresight (minus geometry)
    assert np.argmax(r) == 0


def test_half_power_at_half_the_main_lobe():
    from channel.antenna import directional_gain_db
    g = directional_gain_db(np.cos(np.deg2rad([0.0, 22.5, 90.0, 180.0])), ANT)
    np.testing.assert_allclose(g - ANT.peak_gain_dbi,
                               [0.0, -3.0, -ANT.max_attenuation_db, -ANT.max_attenuation_db], atol=1e-9)


def test_yaw_rotates_the_best_antenna():
    radios = _quad_and_omni([10.0, 0.0, 0.0], yaw=np.pi / 2)  # antenna 4 (270 deg) now faces +x
    _, best = diversity(rss_matrix(antenna_geometry(radios, ANT), RF31, ANT))
    assert best[0, 1] == 3


def test_diversity_is_the_maximum_over_antennas():
    rng = np.random.default_rng(3)
    radios = RadioBatch.level(rng.uniform(0, 5, (6, 3)), ("quad4",) * 3 + ("omni",) * 3, rng.uniform(-3, 3, 6))
    meas = measure_rf(radios, RF31, ANT, rng)
    np.testing.assert_array_equal(meas.pair_rss, meas.rss_per_antenna.max(axis=-1))
    k = meas.best_antenna
    np.testing.assert_array_equal(np.take_along_axis(meas.rss_per_antenna, k[..., None], -1)[..., 0], meas.pair_rss)
    np.testing.assert_array_equal(meas.aggregate, meas.aggregate_per_antenna.max(axis=-1))


def test_aggregate_is_linear_power_sum_over_vicinity():
    radios = RadioBatch.level(np.array([[0, 0, 0], [1.0, 0, 0], [0, 2.0, 0], [0, 0, 9.0]]), ("omni",) * 4)
    rss = rss_matrix(antenna_geometry(radios, ANT), RF31, ANT)
    mask = neighbours(radios.positions, 3.0)
    agg = aggregate_rss(rss, mask)
    expected = 10 * np.log10(10 ** (rss[0, 1, 0] / 10) + 10 ** (rss[0, 2, 0] / 10))
    assert agg[0, 0] == pytest.approx(expected, abs=1e-4)
    assert np.isneginf(agg[3]).all()  # 9 m away: nobody in its vicinity (3.15)


def test_shadowing_statistics_and_omni_antennas_share_a_draw():
    rng = np.random.default_rng(7)
    directional = np.array([True, False] * 20)
    chi = draw_shadowing(rng, directional, 4.0)
    off = chi[0, :, 2, :]  # two quads: 16 independent entries per pair
    assert chi.std() == pytest.approx(4.0, rel=0.05)
    assert np.unique(off).size == 16
    assert np.all(chi[1, :, :, :] == chi[1, :1, :, :])  # omni node: one value over k


def test_correlated_shadowing_keeps_variance_and_correlation():
    rng = np.random.default_rng(11)
    directional = np.ones(30, dtype=bool)
    a = draw_shadowing(rng, directional, 2.0)
    b = evolve_shadowing(a, rng, directional, 2.0, 0.8)
    iu = np.triu_indices(120, 1)
    x, y = a.reshape(120, 120)[iu], b.reshape(120, 120)[iu]
    assert np.corrcoef(x, y)[0, 1] == pytest.approx(0.8, abs=0.02)
    assert y.std() == pytest.approx(2.0, rel=0.03)
    rho = spatial_correlation(np.array([0.0, 1.0]), 2.0)
    assert rho[0, 0, 1, 0] == pytest.approx(np.exp(-0.5))


def test_the_seed_decides_the_shadowing_and_nothing_else():
    radios = RadioBatch.level(np.arange(12.0).reshape(4, 3), ("quad4", "omni", "quad4", "omni"))
    a = measure_rf(radios, RF31, ANT, np.random.default_rng(5))
    b = measure_rf(radios, RF31, ANT, np.random.default_rng(6))
    assert not np.array_equal(a.rss_per_antenna, b.rss_per_antenna)  # the draw is the generator's
    calm = load_rf("rf_table_3_1", shadowing_sigma_db=0.0)
    c = measure_rf(radios, calm, ANT, np.random.default_rng(5))
    d = measure_rf(radios, calm, ANT, np.random.default_rng(6))
    np.testing.assert_array_equal(c.rss_per_antenna, d.rss_per_antenna)  # no other randomness


def _rotation(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


coords = st.floats(-20, 20, allow_nan=False)
angles = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coords, coords, coords, angles, angles, angles, st.booleans()), min_size=2, max_size=6),
       st.integers(0, 2**32 - 1))
def test_rf_link_is_symmetric(nodes, seed):
    pos = np.array([n[:3] for n in nodes])
    rot = np.array([_rotation(*n[3:6]) for n in nodes])
    kinds = tuple("quad4" if n[6] else "omni" for n in nodes)
    geometry = antenna_geometry(RadioBatch(pos, rot, kinds), ANT)
    chi = draw_shadowing(np.random.default_rng(seed), np.array([n[6] for n in nodes]), 3.0)
    pair = antenna_pair_rss(geometry, RF31, ANT, chi)
    np.testing.assert_allclose(pair, pair.transpose(2, 3, 0, 1), atol=1e-3)
    best = rss_matrix(geometry, RF31, ANT, chi).max(-1)
    np.testing.assert_allclose(best, best.T, atol=1e-3)
