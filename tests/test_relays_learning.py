"""Pure pieces of the several-relays controller: springs (3.26), antenna state (3.27)-(3.28),
reward (3.29), Q-learning (3.30)-(3.32), Algorithm 3.2 and the Q-table exchange payload."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mission.relays.antenna_state import antenna_state, reward, sensor_aggregate
from mission.relays.exchange import ExchangeLedger, decode_table, encode_table
from mission.relays.qlearning import (ACTION_VECTORS, RelayLearner, choose_action, cooperative_combine,
                                      empty_table, exploration_probability, individual_update,
                                      reference_position)
from mission.relays.learning_relay import outside_distance
from mission.relays.springs import SpringGains, spring_acceleration

G = SpringGains()


def test_spring_at_rest_length_exerts_nothing():
    u = spring_acceleration([0, 0, 1], [0, 0, 0], [[1.5, 0, 0]], None, G)
    np.testing.assert_allclose(u, [0, 0], atol=1e-12)


def test_stretched_spring_pulls_and_compressed_pushes():
    pull = spring_acceleration([0, 0], [0, 0], [[2.5, 0]], None, G)
    push = spring_acceleration([0, 0], [0, 0], [[0, 0.5]], None, G)
    np.testing.assert_allclose(pull, [G.k2 * 1.0, 0])       # k2 (l - mu_r) e
    np.testing.assert_allclose(push, [0, -G.k2 * 1.0])


def test_damping_and_reference_terms_of_3_26():
    u = spring_acceleration([1, 1, 2], [0.2, -0.4, 0.0], [], [2, 0.5], G)
    np.testing.assert_allclose(u, [-G.k3 * 0.2 - G.k4 * (1 - 2), G.k3 * 0.4 - G.k4 * (1 - 0.5)])
    # r1 during the deployment: k4 = 0 drops the reference
    np.testing.assert_allclose(spring_acceleration([1, 1], [0, 0], [], [5, 5], G, k4=0.0), [0, 0])


def test_spring_acts_in_the_plane_only():
    # base on the ground 1.5 m aside, relay 1 m up: the horizontal length is at rest
    np.testing.assert_allclose(spring_acceleration([0, 0, 1.0], [0, 0, 0], [[1.5, 0, 0]], None, G), 0, atol=1e-12)


def test_damped_springs_come_to_rest_near_mu_r():
    # three relays, D_r1 = {b, r2, r3}, D_r2 = D_r3 = {r1}, double integrators, dt 0.005 s
    base = np.array([-1.75, 1.75])
    q = np.array([[-1.5, 1.5], [-1.4, 1.4], [-1.6, 1.3]])
    v = np.zeros_like(q)
    for _ in range(int(8 / 0.005)):
        u = np.array([spring_acceleration(q[0], v[0], [base, q[1], q[2]], None, G),
                      spring_acceleration(q[1], v[1], [q[0]], None, G),
                      spring_acceleration(q[2], v[2], [q[0]], None, G)])
        v += 0.005 * u
        q += 0.005 * v
    assert np.abs(v).max() < 1e-2  # at rest (mm/s) 8 s after the start
    d = [np.linalg.norm(q[0] - base), np.linalg.norm(q[0] - q[1]), np.linalg.norm(q[0] - q[2])]
    np.testing.assert_allclose(d, 1.5, atol=0.05)


def test_aggregate_counts_only_sensors_in_the_vicinity():
    rss = np.array([[-60.0, -70, -80, -90], [-60, -60, -60, -60], [-30, -30, -30, -30]])
    agg = sensor_aggregate(rss, [True, True, False])
    np.testing.assert_allclose(agg[0], 10 * np.log10(2e-6))  # -60 dBW + -60 dBW
    assert antenna_state(agg) == (pytest.approx(10 * np.log10(2e-6)), 0)
    none = sensor_aggregate(rss, [False] * 3)
    assert np.isneginf(none).all() and antenna_state(none)[1] == 0
    assert reward(-69.0, -70.0) == 100.0 and reward(-70.0, -70.0) == 0.0 and reward(-np.inf, -70) == 0.0


def test_individual_update_is_3_30():
    q = empty_table()
    q[1] = [0, 10, 0, 0, 0]
    q_bar = individual_update(q, 0, 2, 100.0, 1, eta=0.2, gamma=0.25)
    assert q_bar[0, 2] == pytest.approx(0.2 * (100 + 0.25 * 10))
    q_bar[0, 2] = 0.0
    np.testing.assert_array_equal(q_bar, q)  # only (x, u) changes; q untouched


def test_combine_mean_weighs_own_by_w():
    own, a, b = np.full((4, 5), 10.0), np.full((4, 5), 20.0), np.full((4, 5), 40.0)
    np.testing.assert_allclose(cooperative_combine(own, [a, b], 0.5), 20.0)
    np.testing.assert_allclose(cooperative_combine(own, [a, b], 0.5, "sum"), 35.0)
    np.testing.assert_array_equal(cooperative_combine(own, [a, b], 1.0), own)  # independent
    np.testing.assert_array_equal(cooperative_combine(own, [], 0.5), own)      # all lost


def test_mean_stays_bounded_where_the_printed_sum_grows():
    # three relays always rewarded, r1 with two neighbours: the bound is 100 / (1 - gamma)
    eta, gamma, w = 0.2, 0.25, 0.5
    for reduce, bounded in (("mean", True), ("sum", False)):
        q = [empty_table() for _ in range(3)]
        for _ in range(400):
            bars = [individual_update(qi, 0, 0, 100.0, 0, eta, gamma) for qi in q]
            q = [cooperative_combine(bars[0], [bars[1], bars[2]], w, reduce),
                 cooperative_combine(bars[1], [bars[0]], w, reduce),
                 cooperative_combine(bars[2], [bars[0]], w, reduce)]
        assert (max(qi.max() for qi in q) <= 100 / (1 - gamma) + 1e-6) == bounded


def test_epsilon_greedy_explores_with_1_over_t_plus_1():
    assert exploration_probability(0) == 1.0 and exploration_probability(3) == 0.25
    q = empty_table()
    q[2, 3] = 5.0
    rng = np.random.default_rng(1)
    picks = np.array([choose_action(q, 2, 9, rng) for _ in range(20000)])
    # greedy 0.9 + explore 0.1 / 5 of the time
    assert np.mean(picks == 3) == pytest.approx(0.9 + 0.1 / 5, abs=0.01)
    assert np.mean(picks == 0) == pytest.approx(0.1 / 5, abs=0.005)


def test_reference_position_moves_delta_l_along_the_action():
    np.testing.assert_allclose(reference_position(np.array([1.0, 2.0, 1.0]), 2, 0.75), [1.0, 2.75])
    np.testing.assert_allclose(ACTION_VECTORS[4], [0, 0])


def test_learner_follows_algorithm_3_2():
    learner = RelayLearner(eta=0.2, gamma=0.25, w=0.5, rng=np.random.default_rng(0))
    u0 = learner.learn(1, 0.0, [])  # t = 0: no update, a random action
    assert learner.q.max() == 0.0 and learner.previous == (1, u0)
    neighbour = np.full((4, 5), 8.0)
    learner.learn(2, 100.0, [neighbour])
    expected_bar = 0.2 * 100.0
    assert learner.q_bar[1, u0] == pytest.approx(expected_bar)
    assert learner.q[1, u0] == pytest.approx(0.5 * expected_bar + 0.5 * 8.0)
    assert learner.q[0, 0] == pytest.approx(4.0) and learner.combined_with == [1]


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31), st.lists(st.floats(-1e3, 1e3), min_size=20, max_size=20))
def test_exchange_payload_round_trips(t, values):
    table = np.array(values).reshape(4, 5)
    got_t, got = decode_table(encode_table(t, table))
    assert got_t == t and np.array_equal(got, table)


def test_ledger_counts_lost_tables():
    ledger = ExchangeLedger(("r2", "r3"), settle_steps=24)
    ledger.record_sent(0, 2)
    ledger.record_sent(25, 2)
    ledger.receive("r2", encode_table(0, empty_table()))
    ledger.receive("r3", encode_table(0, empty_table()))
    ledger.receive("r2", encode_table(1, np.ones((4, 5))))
    ledger.receive("x", encode_table(1, np.ones((4, 5))))  # not a neighbour
    ledger.receive("r3", b"junk")
    assert ledger.delivered == 3 and ledger.rejected == 2
    assert ledger.lost(40) == 0 and ledger.lost(49) == 1 and ledger.settled(49) == 4
    tables = ledger.take()
    assert len(tables) == 2 and tables[0].max() == 1.0 and ledger.take() == []


def test_no_sensor_call_holds_and_ends_the_episode_without_bootstrapping():
    learner = RelayLearner(eta=0.2, gamma=0.25, w=1.0, rng=np.random.default_rng(1))
    learner.q[:] = 50.0  # a future worth bootstrapping, if there were a next state
    u0 = learner.learn(2, 0.0, [])
    assert learner.learn(None, 0.0, []) is None  # no state of (3.28): no action
    # the move that lost every sensor earns 0 and nothing from the (undefined) next state
    assert learner.q[2, u0] == pytest.approx(50.0 + 0.2 * (0.0 - 50.0))
    assert learner.previous is None and learner.t == 2
    before = learner.q.copy()
    u2 = learner.learn(1, 100.0, [])  # a new episode: no pair waited for this reward
    np.testing.assert_array_equal(learner.q, before)
    assert learner.previous == (1, u2)


def test_a_holding_relay_still_averages_the_tables_that_arrive():
    learner = RelayLearner(eta=0.2, gamma=0.25, w=0.5, rng=np.random.default_rng(2))
    learner.learn(None, 0.0, [])
    assert learner.learn(None, 0.0, [np.full((4, 5), 10.0)]) is None
    np.testing.assert_allclose(learner.q, 5.0)  # 0.5 own (0) + 0.5 neighbour's
    np.testing.assert_allclose(learner.q_bar, 0.0)  # what it sends: its own, unchanged


@pytest.mark.parametrize("position, action, expected", [
    ((1.8, 0.0), 0, (2.0, 0.0)),     # North (+x) past x_max
    ((-1.9, 1.9), 2, (-1.9, 2.0)),   # East (+y) past y_max
    ((-1.5, -1.6), 3, (-1.5, -2.0)),  # West (-y) past y_min
    ((0.0, 0.0), 1, (-0.75, 0.0)),   # inside: unchanged
])
def test_reference_is_clamped_into_the_workspace(position, action, expected):
    workspace = (-2.0, 2.0, -2.0, 2.0, 1.5)
    q_ref = reference_position(np.array([*position, 1.0]), action, 0.75, workspace)
    np.testing.assert_allclose(q_ref, expected)
    assert outside_distance(q_ref, workspace) == 0.0


def test_outside_distance_is_the_planar_gap_to_the_workspace():
    workspace = (-2.0, 2.0, -2.0, 2.0, 1.5)
    assert outside_distance(np.array([2.3, 2.4, 1.0]), workspace) == pytest.approx(0.5)
    assert outside_distance(np.array([-2.5, 0.0, 1.0]), workspace) == pytest.approx(0.5)
    assert outside_distance(np.array([1.0, -1.0, 1.0]), workspace) == 0.0
