"""Connectivity matrix (3.22), Laplacian (3.23), relative connectivity index (3.24)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from channel.antenna import RadioBatch
from channel.measurement import measure_rf
from channel.network import connectivity, connectivity_matrix
from channel.params import load_antenna, load_rf


def test_threshold_needs_both_directions():
    rss = np.array([[-np.inf, -60.0], [-80.0, -np.inf]])
    np.testing.assert_array_equal(connectivity_matrix(rss, -70.0), [[0, 0], [0, 0]])
    np.testing.assert_array_equal(connectivity_matrix(np.maximum(rss, rss.T), -70.0), [[0, 1], [1, 0]])


def test_chain_and_split():
    rss = np.full((4, 4), -100.0)
    for i, j in [(0, 1), (1, 2)]:
        rss[i, j] = rss[j, i] = -50.0
    g = connectivity(rss, -70.0)
    assert (g.n_components, g.rank) == (2, 2)
    assert g.index == pytest.approx(2 / 3)
    assert g.labels[0] == g.labels[2] != g.labels[3]
    np.testing.assert_array_equal(g.laplacian.sum(axis=1), 0)


def test_table_3_1_range_decides_the_link():
    # v = -70 dB with Table 3.1: omni nodes link up to ~4.47 m (25 log10(d / 0.5) = 23.76)
    rf, ant = load_rf("rf_table_3_1", shadowing_sigma_db=0.0), load_antenna()
    near = RadioBatch.level(np.array([[0, 0, 0], [4.3, 0, 0]]), ("omni", "omni"))
    far = RadioBatch.level(np.array([[0, 0, 0], [4.6, 0, 0]]), ("omni", "omni"))
    rng = np.random.default_rng(0)
    assert measure_rf(near, rf, ant, rng).graph.index == 1.0
    assert measure_rf(far, rf, ant, rng).graph.index == 0.0


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 100), st.integers(0, 2**32 - 1), st.floats(0.0, 0.1))
def test_laplacian_rank_is_nodes_minus_components(n, seed, density):
    rng = np.random.default_rng(seed)
    rss = np.where(rng.random((n, n)) < density, -50.0, -90.0)
    rss = np.maximum(rss, rss.T)
    g = connectivity(rss, -70.0)
    assert np.linalg.matrix_rank(g.laplacian.astype(float)) == n - g.n_components == g.rank
    assert (g.index == 1.0) == (g.n_components == 1)
    # labels agree with graph reachability: every edge joins equal labels
    i, j = np.nonzero(g.matrix)
    assert np.all(g.labels[i] == g.labels[j])
    assert len(np.unique(g.labels)) == g.n_components
    assert np.all(g.labels <= np.arange(n))  # label = smallest node index in the component
