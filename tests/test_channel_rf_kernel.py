"""The distinct-antenna fast path agrees with the padded (N, 4, N, 4) reference model to 1e-3 dB."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from channel.antenna import RadioBatch, antenna_geometry
from bridge.geometry import rotation_from_quaternion
from channel.measurement import measure_rf
from channel.params import load_antenna, load_rf
from channel.rf import aggregate_rss, antenna_pair_rss, diversity, neighbours, rss_matrix
from channel.rf_kernel import AntennaIndex, distinct_pair_rss, rss_per_antenna
from channel.shadowing import (draw_distinct_shadowing, draw_shadowing, evolve_distinct_shadowing,
                               evolve_shadowing, spatial_correlation)

RF31, ANT = load_rf("rf_table_3_1"), load_antenna()


TOLERANCE_DB = 1e-3  # float32 pair terms against the float64 reference: ~1e-5 dB apart


def _assert_rss_close(fast: np.ndarray, reference: np.ndarray) -> None:
    """Same -inf entries (self pairs, nodes off the air); finite entries within TOLERANCE_DB."""
    assert fast.shape == reference.shape
    assert np.array_equal(np.isneginf(fast), np.isneginf(reference))
    finite = np.isfinite(reference)
    np.testing.assert_allclose(fast[finite], reference[finite], rtol=0, atol=TOLERANCE_DB)


def _margin(per_antenna: np.ndarray) -> np.ndarray:
    """Gap between the best and the second-best receive antenna, dB, shape (N, N)."""
    ordered = np.sort(np.where(np.isfinite(per_antenna), per_antenna, -1e9), axis=-1)
    return ordered[..., -1] - ordered[..., -2]


def _radios(rng: np.random.Generator, n: int, spread: float = 30.0) -> RadioBatch:
    kinds = tuple(rng.choice(["quad4", "omni"], n))
    return RadioBatch(rng.uniform(-spread, spread, (n, 3)), rotation_from_quaternion(rng.normal(size=(n, 4))),
                      kinds)


def test_index_counts_four_antennas_per_directional_node_and_one_per_omni():
    index = AntennaIndex.of(np.array([True, False, True, False, False]))
    assert index.size == 4 + 1 + 4 + 1 + 1
    assert index.start.tolist() == [0, 4, 5, 9, 10]
    assert index.slot.reshape(5, 4).tolist() == [[0, 1, 2, 3], [4, 4, 4, 4], [5, 6, 7, 8],
                                                 [9, 9, 9, 9], [10, 10, 10, 10]]
    # each distinct antenna's representative slot maps back to it
    assert np.array_equal(index.slot[index.rep], np.arange(index.size))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(0, 2**32 - 1), st.booleans())
def test_distinct_kernel_agrees_with_the_padded_reference(n, seed, shadowed):
    rng = np.random.default_rng(seed)
    radios = _radios(rng, n)
    geometry = antenna_geometry(radios, ANT)
    index = AntennaIndex.of(radios.directional)
    chi = draw_shadowing(np.random.default_rng(seed), radios.directional, 4.0) if shadowed else None
    chi_c = draw_distinct_shadowing(np.random.default_rng(seed), index.size, 4.0) if shadowed else None
    if shadowed:  # same draws, compact form
        assert np.array_equal(chi_c[np.ix_(index.slot, index.slot)].reshape(n, 4, n, 4), chi)
    reference = antenna_pair_rss(geometry, RF31, ANT, chi).reshape(4 * n, 4 * n)
    fast = distinct_pair_rss(geometry, index, RF31, ANT, chi_c)
    _assert_rss_close(fast[np.ix_(index.slot, index.slot)], reference)
    _assert_rss_close(rss_per_antenna(fast, index), rss_matrix(geometry, RF31, ANT, chi))


@pytest.mark.parametrize("rho_kind", ["scalar", "spatial"])
def test_compact_shadowing_evolves_like_the_padded_one(rho_kind):
    rng = np.random.default_rng(3)
    directional = rng.random(9) < 0.5
    index = AntennaIndex.of(directional)
    moved = rng.uniform(0.0, 0.5, 9)
    rho = 0.9 if rho_kind == "scalar" else spatial_correlation(moved, 1.0)
    padded = draw_shadowing(np.random.default_rng(1), directional, 3.0)
    compact = draw_distinct_shadowing(np.random.default_rng(1), index.size, 3.0)
    a, b = np.random.default_rng(2), np.random.default_rng(2)
    for _ in range(3):
        padded = evolve_shadowing(padded, a, directional, 3.0, rho)
        compact = evolve_distinct_shadowing(compact, b, 3.0, index.pair_values(rho))
    assert np.array_equal(compact[np.ix_(index.slot, index.slot)].reshape(9, 4, 9, 4), padded)
    assert np.array_equal(compact, compact.T)  # reciprocal (3.18)


def _reference_measure(radios, rng, previous, rho):
    """measure_rf as it was before the fast path: padded chi, padded kernel."""
    d = radios.directional
    chi = (draw_shadowing(rng, d, RF31.shadowing_sigma_db) if previous is None
           else evolve_shadowing(previous, rng, d, RF31.shadowing_sigma_db, rho))
    per_antenna = rss_matrix(antenna_geometry(radios, ANT), RF31, ANT, chi)
    best, best_k = diversity(per_antenna)
    agg_k = aggregate_rss(per_antenna, neighbours(radios.positions, RF31.vicinity_m))
    return per_antenna, best, best_k, agg_k, chi


def test_measure_rf_over_correlated_steps_agrees_with_the_padded_pipeline():
    rng = np.random.default_rng(11)
    radios = _radios(rng, 23, spread=15.0)
    fast_rng, ref_rng = np.random.default_rng(5), np.random.default_rng(5)
    chi_fast = chi_ref = None
    index = AntennaIndex.of(radios.directional)
    for _ in range(4):
        meas = measure_rf(radios, RF31, ANT, fast_rng, chi_fast, 0.8)
        per_antenna, best, best_k, agg_k, chi_ref = _reference_measure(radios, ref_rng, chi_ref, 0.8)
        chi_fast = meas.shadowing_db
        _assert_rss_close(meas.rss_per_antenna, per_antenna)
        _assert_rss_close(meas.pair_rss, best)
        clear = _margin(per_antenna) > 2 * TOLERANCE_DB  # the choice is not a near tie
        assert np.array_equal(meas.best_antenna[clear], best_k[clear])
        _assert_rss_close(meas.aggregate_per_antenna, agg_k)
        assert np.array_equal(chi_fast[np.ix_(index.slot, index.slot)].reshape(chi_ref.shape), chi_ref)
    assert 0 < meas.graph.matrix.sum() < 23 * 22  # a non-trivial graph was compared


def test_measure_rf_rejects_shadowing_state_of_another_batch():
    rng = np.random.default_rng(0)
    radios = _radios(rng, 5)
    with pytest.raises(ValueError, match="previous shadowing"):
        measure_rf(radios, RF31, ANT, rng, np.zeros((3, 3), np.float32), 0.5)


def test_unbounded_vicinity_and_its_aggregate_equal_the_general_path():
    rng = np.random.default_rng(4)
    radios = _radios(rng, 12, spread=1e3)
    everyone = neighbours(radios.positions, np.inf)
    general = neighbours(radios.positions, np.full(12, 1e9))
    assert np.array_equal(everyone, general) and not everyone.diagonal().any()
    per_antenna = rss_matrix(antenna_geometry(radios, ANT), RF31, ANT)
    lin = np.where(general[:, :, None], 10.0 ** (per_antenna / 10.0), 0.0)
    with np.errstate(divide="ignore"):
        expected = 10.0 * np.log10(lin.sum(axis=1))
    assert np.array_equal(aggregate_rss(per_antenna, everyone), expected)
    partial = general.copy()
    partial[0, 1:6] = False  # a finite vicinity still masks
    assert aggregate_rss(per_antenna, partial)[0, 0] < expected[0, 0]
