"""The sensitivity cutoff (decision 22): kept pairs equal the full model, cut pairs could not link."""

import math

import numpy as np
import pytest

from bridge.participant import StepInfo, in_process
from bridge.schemas import net
from bridge.schemas.clock import Message
from bridge.schemas.state import BodyKind, BodyState
from channel import service
from channel.antenna import RadioBatch
from channel.bench import CUTOFF_SIGMAS, field_layout
from channel.cutoff import (KeptPairs, PairShadowing, above_threshold_bound, cut_link_probability,
                            cutoff_distances, path_loss_inverse_m)
from channel.measurement import measure_rf
from channel.params import load_antenna, load_rf
from channel.rf import path_loss_db

ANTENNA = load_antenna()


def field(seed, n):
    rng = np.random.default_rng(seed)
    kinds = tuple("quad4" if i % 2 == 0 else "omni" for i in range(n))
    return RadioBatch.level(field_layout(rng, n), kinds, rng.uniform(-np.pi, np.pi, n))


def full_and_cut(radios, rf, k_sigma, seed=0):
    """Full model and cutoff on one shadowing realisation (chi frozen, rho = 1)."""
    rng = np.random.default_rng(seed)
    chi = measure_rf(radios, rf, ANTENNA, rng).shadowing_db
    full = measure_rf(radios, rf, ANTENNA, rng, chi, 1.0)
    cut_rf = load_rf("rf_table_3_1", **{**_fields(rf), "cutoff_sigmas": k_sigma})
    shared = None if rf.shadowing_sigma_db == 0 else PairShadowing.from_distinct(chi, radios.directional)
    return full, measure_rf(radios, cut_rf, ANTENNA, rng, shared, 1.0)


def _fields(rf):
    return {f: getattr(rf, f) for f in rf.__dataclass_fields__}


@pytest.mark.parametrize("inverse_of", [20.0, 39.0, 60.0, 95.0])
def test_path_loss_inverse_is_the_inverse_on_both_segments(inverse_of):
    rf = load_rf("rf_table_3_1")  # d_o = 0.5 m: 34.0 dB there, so 20 and 60 dB sit on either side
    assert float(path_loss_db(path_loss_inverse_m(inverse_of, rf), rf)) == pytest.approx(inverse_of, abs=1e-9)


def test_cutoff_distance_is_where_the_best_case_reaches_v():
    rf = load_rf("rf_table_3_1")
    table = cutoff_distances(rf, ANTENNA, 5.0)
    # omni-omni: p_TX - PL(d) + 5 sigma = v at 5.0 m (4.456 m without the 1.25 dB)
    assert table[0, 0] == pytest.approx(4.456 * 10 ** (1.25 / 25.0), rel=1e-3)
    best_case = rf.tx_power_dbw + 2 * ANTENNA.peak_gain_dbi + 5.0 * rf.shadowing_sigma_db
    antenna_distance = table[1, 1] - 2 * ANTENNA.arm_length_m
    assert best_case - float(path_loss_db(antenna_distance, rf)) == pytest.approx(rf.rss_threshold_db)
    assert table[0, 1] == table[1, 0] and table[0, 0] < table[0, 1] < table[1, 1]


@pytest.mark.parametrize("seed, gated", [(0, False), (1, False), (2, True)])
def test_cutoff_equals_the_full_model_on_kept_pairs_and_cut_pairs_are_below_v(seed, gated):
    rf = load_rf("rf_table_3_1", vicinity_m=3.0 if gated else 1.0, vicinity_gates_links=gated)
    radios = field(seed, 120)
    full, cut = full_and_cut(radios, rf, CUTOFF_SIGMAS, seed)
    others = ~np.eye(120, dtype=bool)
    kept = np.isfinite(cut.pair_rss) & others
    assert 0.02 < kept.mean() < 0.5  # the cutoff does cut, and keeps pairs
    np.testing.assert_allclose(cut.rss_per_antenna[kept], full.rss_per_antenna[kept], atol=1e-3)
    np.testing.assert_array_equal(cut.best_antenna[kept], full.best_antenna[kept])
    assert full.pair_rss[others & ~kept].max() < rf.rss_threshold_db
    np.testing.assert_array_equal(cut.graph.matrix, full.graph.matrix)  # no link lost or gained
    assert cut.graph.index == full.graph.index and cut.graph.n_components == full.graph.n_components
    np.testing.assert_array_equal(cut.link_allowed, full.link_allowed)
    # the vicinity (1 m, Table 3.1; 3 m) lies inside the cutoff: the aggregate (3.19) is unchanged
    np.testing.assert_allclose(cut.aggregate, full.aggregate, atol=1e-3)


def test_noise_free_cutoff_is_exact_and_bounds_unbounded_aggregates_from_below():
    rf = load_rf("rf_table_3_1", shadowing_sigma_db=0.0, vicinity_m=math.inf)
    radios = field(3, 80)
    full, cut = full_and_cut(radios, rf, 0.0)
    np.testing.assert_array_equal(cut.graph.matrix, full.graph.matrix)
    kept = np.isfinite(cut.pair_rss) & ~np.eye(80, dtype=bool)
    np.testing.assert_allclose(cut.pair_rss[kept], full.pair_rss[kept], atol=1e-3)
    # an unbounded vicinity sums every pair in the full model; the cutoff leaves out the cut
    # pairs, each below v but many: its aggregate is a lower bound, and a loose one
    assert np.all(cut.aggregate <= full.aggregate + 1e-3)
    assert (full.aggregate - cut.aggregate).max() > 3.0


def test_cut_pairs_bound_is_below_the_k_sigma_bound():
    rf = load_rf("rf_table_3_1")
    radios = field(4, 150)
    pairs = KeptPairs.within(radios.positions, radios.directional, cutoff_distances(rf, ANTENNA, 5.0))
    i, j = np.triu_indices(150, 1)
    cut = ~np.isin(i * 150 + j, pairs.keys)
    d = np.linalg.norm(radios.positions[i] - radios.positions[j], axis=1)
    dir_i, dir_j = radios.directional[i], radios.directional[j]
    bound = above_threshold_bound(d[cut], dir_i[cut], dir_j[cut], rf, ANTENNA)
    k_sigma_bound = cut_link_probability(5.0, rf.shadowing_sigma_db, 16)
    assert k_sigma_bound == pytest.approx(4.6e-6, rel=0.01) and bound.max() <= k_sigma_bound
    kept_bound = above_threshold_bound(d[~cut], dir_i[~cut], dir_j[~cut], rf, ANTENNA)
    assert kept_bound.max() == 1.0  # some kept pairs are well inside the range


def test_kept_shadowing_evolves_and_new_pairs_draw_fresh():
    rf = load_rf("rf_table_3_1", cutoff_sigmas=5.0)
    radios = field(5, 100)
    rng = np.random.default_rng(0)
    first = measure_rf(radios, rf, ANTENNA, rng).shadowing_db
    frozen = measure_rf(radios, rf, ANTENNA, rng, first, 1.0).shadowing_db
    np.testing.assert_array_equal(frozen.chi_db, first.chi_db)  # rho = 1: every kept pair frozen
    # move the odd half 30 m along x: some of their pairs leave, new ones form
    moved = radios.positions.copy()
    moved[1::2, 0] += 30.0
    later = measure_rf(RadioBatch(moved, radios.rotations, radios.kinds), rf, ANTENNA, rng,
                       first, 1.0).shadowing_db
    stay = np.isin(later.keys, first.keys)
    assert stay.any() and (~stay).any()
    np.testing.assert_array_equal(later.chi_db[stay], first.chi_db[np.isin(first.keys, later.keys)])
    fresh = later.chi_db[~stay]
    assert not np.isin(fresh, first.chi_db).any()
    # an omni node has one antenna: its padded slots share a value
    omni_first = ~radios.directional[later.keys // 100]
    assert np.all(later.chi_db[omni_first] == later.chi_db[omni_first][:, :1, :])


@pytest.mark.parametrize("shadowing", ["iid", "temporal", "spatial", "frozen"])
def test_service_with_the_cutoff_reports_far_nodes_as_no_link(tmp_path, shadowing):
    params = {"nodes": ["a", "b", "far"], "shadowing": shadowing,
              "rf_overrides": {"cutoff_sigmas": 5.0}}
    svc = in_process(service, "channel", params, tmp_path, 10_000, 0)
    try:
        bodies = [("a", BodyKind.QUADROTOR, (0, 0, 0.5)), ("b", BodyKind.ROVER, (3, 0, 0)),
                  ("far", BodyKind.QUADROTOR, (60, 0, 0.5))]  # 47.2 m: quad-quad cutoff
        for k in range(4):  # "far" joins at step 1: the shadowing restarts
            messages = [Message(n, 0, f"state/{n}", BodyState(kind, k * 10_000,
                                                             np.array(p, float) + 0.01 * k).encode())
                        for n, kind, p in bodies if k or n != "far"]
            svc.step(StepInfo(k, k * 10_000, 10_000), messages)
            out = svc.context.take_outbox()[2]
            svc.context.run_deferred()
    finally:
        svc.close()
    table = {k: net.RssReport.decode(p) for _, k, p in out if k.startswith("net/rss/")}
    # a node reports only the neighbours within the cutoff: "far" hears nobody, nobody hears it
    assert table["net/rss/far"].neighbours == ()
    a = table["net/rss/a"]
    assert a.neighbours == ("b",) and a.connected[0] and np.isfinite(a.pair_rss[0])
    assert a.rss_from("far") == -np.inf


def test_bench_reports_the_cutoff_beside_the_full_model():
    from channel.bench import run_bench

    report = run_bench([10], steps=2, baseline_max=0, cutoff_counts=[60, 120], full_max=60)
    rows = report["cutoff"]["counts"]
    assert rows["60"]["full_model_ms_per_step"] > 0 and rows["120"]["full_model_ms_per_step"] is None
    assert rows["120"]["model_ms_per_step"] > 0 and rows["120"]["service_ms_per_step"] > 0
    effect = report["cutoff"]["effect"]
    assert effect["radios"] == 60 and 0 < effect["pairs_kept_fraction"] < 1
    assert effect["links_lost"] == effect["links_gained"] == 0
    assert effect["index_cutoff"] == effect["index_full"]
    assert effect["max_rss_difference_on_kept_db"] < 1e-3
    assert effect["max_full_rss_of_cut_pair_dbw"] < effect["threshold_dbw"]
    assert 0 <= effect["expected_links_lost_bound"] < 1e-3
