"""Coalition formation (Ch. 5): hand-worked assignment, Algorithm 5.2, heterogeneity, MILP, generator."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.coalition.assignment import BipartiteGraph, matching_weight, max_weight_matching, padded_matching
from mission.coalition.building import build_coalition
from mission.coalition.exact import minimum_coalition
from mission.coalition.generate import random_instance
from mission.coalition.heterogeneity import (coalition_entropy, coalition_heterogeneity, entropy, heterogeneity,
                                             heterogeneity_as_printed, rao_quadratic_entropy, squared_distances)
from mission.coalition.model import (CoalitionInputError, InfeasibleTask, Problem, coalition_vector, executes,
                                     insufficiency, surplus)
from mission.coalition.solution import heuristic, optimum

# worked by hand in the docstring of test_algorithm_5_2_by_hand
HAND = Problem([4.0, 3.0], [[3, 0], [0, 2.5], [1, 1], [2, 1.5]])


# --- assignment ---------------------------------------------------------------------------
def test_matching_by_hand():
    # a1-r1 (3) + a3-r2 (4) = 7 beats a2-r1 + a3-r2 = 6 and a1-r2 + a2-r1 = 3
    W = np.array([[3.0, 1.0], [2.0, 2.0], [0.0, 4.0]])
    assert max_weight_matching(W) == [(0, 0), (2, 1)]
    assert matching_weight(W, max_weight_matching(W)) == 7.0


def test_matching_keeps_only_edges_of_the_graph():
    # linear_sum_assignment pairs r2 with some agent at weight 0: not an edge, dropped
    W = np.array([[0.0, 0.0], [5.0, 0.0]])
    assert max_weight_matching(W) == [(1, 0)]
    graph = BipartiteGraph.of(W)
    assert graph.edges == ((1, 0),) and graph.is_bipartite()


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 7), st.integers(1, 7), st.data())
def test_rectangular_assignment_is_the_padded_one_of_algorithm_5_1(n, m, data):
    # distinct weights: the optimum is unique, so the very pairs must agree, not only the total
    values = data.draw(st.lists(st.integers(0, 10_000), min_size=n * m, max_size=n * m, unique=True))
    W = np.array(values, dtype=float).reshape(n, m)
    W[W < 3000] = 0.0  # some missing edges
    assert max_weight_matching(W) == padded_matching(W)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 6), st.integers(1, 6), st.data())
def test_rectangular_and_padded_totals_agree_with_ties(n, m, data):
    values = data.draw(st.lists(st.integers(0, 3), min_size=n * m, max_size=n * m))
    W = np.array(values, dtype=float).reshape(n, m)
    best = max(sum(W[i, j] for i, j in zip(rows, cols))
               for k in range(min(n, m) + 1)
               for rows in itertools.permutations(range(n), k)
               for cols in itertools.combinations(range(m), k)) if min(n, m) <= 4 else None
    got = matching_weight(W, max_weight_matching(W))
    assert got == matching_weight(W, padded_matching(W))
    if best is not None:
        assert got == best


# --- Algorithm 5.2 ------------------------------------------------------------------------
def test_algorithm_5_2_by_hand():
    """w^tau = (4, 3); a1 = (3, 0), a2 = (0, 2.5), a3 = (1, 1), a4 = (2, 1.5).

    Pass 1: M = {a1-r1, a2-r2} (5.5 beats a1-r1 + a4-r2 = 5); r1 first (w^tau 4 > 3): a1,
    lack (1, 3); then a2, lack (1, 0.5). Pass 2, rows a1, a2 zeroed: a4-r1 + a3-r2 = 3 beats
    a3-r1 + a4-r2 = 2.5; r1 first: a4, w^C = (5, 4) >= w^tau: done.
    """
    trace = build_coalition(HAND)
    assert trace.members == (0, 1, 3) and trace.matchings == 2
    assert list(coalition_vector(HAND, trace.members)) == [5.0, 4.0]
    assert surplus(HAND, trace.members) == pytest.approx(1 / 4 + 1 / 3)
    assert list(insufficiency(HAND, [0])) == [1.0, 3.0]


def test_milp_by_hand_is_the_fewest_agents_with_least_surplus():
    # no pair covers (4, 3); of the triples a1 a2 a3 = (4, 3.5) has surplus 1/6, a1 a2 a4 = (5, 4) 7/12
    exact = minimum_coalition(HAND)
    assert exact.members == (0, 1, 2) and exact.proven
    best, proven = optimum(HAND)
    assert best.surplus == pytest.approx(0.5 / 3) and proven
    assert heuristic(HAND).cardinality - best.cardinality == 0


@st.composite
def problems(draw, max_agents=9, max_resources=4):
    n = draw(st.integers(2, max_agents))
    m = draw(st.integers(1, max_resources))
    w = np.array(draw(st.lists(st.integers(1, 12), min_size=m, max_size=m)), dtype=float)
    fractions = draw(st.lists(st.sampled_from([0.0, 0.0, 0.25, 0.5, 1.0, 1.0]), min_size=n * m, max_size=n * m))
    W = np.array(fractions).reshape(n, m) * w
    for i in range(n):  # (5.10): nobody covers the task alone
        if np.all(W[i] >= w):
            W[i, draw(st.integers(0, m - 1))] = 0.0
    return Problem(w, W)


def _brute_force_minimum(problem: Problem):
    for k in range(1, problem.n_agents + 1):
        for c in itertools.combinations(range(problem.n_agents), k):
            if executes(problem, c):
                return k
    return None


@settings(max_examples=300, deadline=None)
@given(problems())
def test_every_coalition_returned_executes_the_task_and_infeasible_ones_are_reported(problem):
    feasible = _brute_force_minimum(problem) is not None
    if not feasible:
        with pytest.raises(InfeasibleTask) as raised:
            build_coalition(problem)
        assert raised.value.resources == problem.uncovered() != []
        with pytest.raises(InfeasibleTask):
            minimum_coalition(problem)
        return
    trace = build_coalition(problem)  # terminates with an answer: returns, never loops
    assert executes(problem, trace.members)  # (5.13)
    assert len(set(trace.members)) == len(trace.members)
    assert 1 <= trace.matchings <= problem.n_agents
    assert len(trace.members) >= 2  # Remark 5.2, from (5.10)


@settings(max_examples=150, deadline=None)
@given(problems(max_agents=8))
def test_milp_is_the_brute_force_minimum(problem):
    k = _brute_force_minimum(problem)
    if k is None:
        return
    exact = minimum_coalition(problem)
    assert len(exact.members) == k and executes(problem, exact.members) and exact.proven
    assert len(build_coalition(problem).members) >= k


# --- validation -----------------------------------------------------------------------------
@pytest.mark.parametrize("w, W, words", [
    ([4, 0], [[1, 0], [0, 0]], "positive amount (5.6)"),
    ([4, 3], [[-1, 0], [0, 1]], "< 0 breaks (5.9)"),
    ([4, 3], [[5, 0], [0, 1]], "exceeds the requirement 4, breaks (5.9)"),
    ([4, 3], [[4, 3], [0, 1]], "covers every requirement alone, breaks (5.10)"),
    ([4, 3], [[1, 2, 3]], "must have one row per agent and 2 columns"),
    ([4, math.nan], [[1, 0]], "finite"),
])
def test_inputs_breaking_the_assumptions_are_refused(w, W, words):
    with pytest.raises(CoalitionInputError, match=None) as raised:
        Problem(w, W)
    assert words in str(raised.value) and "\n" not in str(raised.value)


def test_infeasible_task_names_the_resource():
    problem = Problem([4, 3], [[3, 1], [1, 1]], resources=("lift", "radio"))
    with pytest.raises(InfeasibleTask) as raised:
        heuristic(problem)
    assert raised.value.resources == [1]
    assert "'radio'" in str(raised.value) and "Proposition 5.2" in str(raised.value)


# --- heterogeneity ------------------------------------------------------------------------
def test_heterogeneity_by_hand():
    # N = 4, C = {(0, 0), (3, 4)}: d^2 = (9 + 16) / 2 = 12.5 each way, Q = 25 / 16,
    # E = (2 / 4) ln 4, H = E Q = 1.0830; (5.21) as printed uses ||.|| = 5: 2 ln 4 / 128 * 10
    V = np.array([[0.0, 0.0], [3.0, 4.0]])
    assert squared_distances(V).tolist() == [[0.0, 12.5], [12.5, 0.0]]
    assert coalition_entropy(2, 4) == pytest.approx(0.5 * math.log(4))
    assert coalition_heterogeneity(V, 4) == pytest.approx(0.5 * math.log(4) * 25 / 16)
    assert heterogeneity_as_printed(V, 4) == pytest.approx(2 * math.log(4) / 128 * 10)
    assert coalition_heterogeneity(V, 4) != pytest.approx(heterogeneity_as_printed(V, 4))


def test_the_coalition_formulas_are_definitions_5_8_to_5_10_with_p_one_over_n():
    rng = np.random.default_rng(3)
    V = rng.integers(0, 9, size=(5, 3)).astype(float)
    n_agents = 12
    p = np.full(5, 1 / n_agents)
    assert coalition_entropy(5, n_agents) == pytest.approx(entropy(p))
    assert rao_quadratic_entropy(p, squared_distances(V)) == pytest.approx(
        sum(np.sum((a - b) ** 2) / 3 for a in V for b in V) / n_agents**2)
    assert coalition_heterogeneity(V, n_agents) == pytest.approx(heterogeneity(p, squared_distances(V)))


def test_5_18_and_5_19_agree_only_on_unit_differences():
    unit = np.array([[0.0, 0.0], [1.0, 0.0]])  # ||difference|| = 1: squared or not, the same
    assert coalition_heterogeneity(unit, 6) == pytest.approx(heterogeneity_as_printed(unit, 6))


def test_a_homogeneous_coalition_has_no_heterogeneity():
    assert coalition_heterogeneity(np.ones((3, 4)), 10) == 0.0
    assert coalition_heterogeneity(np.zeros((0, 4)), 10) == 0.0


# --- generator (5.22) ---------------------------------------------------------------------
def test_generator_reads_epsilon_as_the_probability_of_a_zero_and_draws_integers():
    rng = np.random.default_rng(0)
    sparse = [random_instance(rng, 200, 5, epsilon=0.8).problem for _ in range(3)]
    dense = [random_instance(rng, 200, 5, epsilon=0.2).problem for _ in range(3)]
    zeros = lambda ps: np.mean([np.mean(p.capabilities == 0) for p in ps])  # noqa: E731
    assert 0.77 < zeros(sparse) < 0.83 and 0.17 < zeros(dense) < 0.23
    for p in sparse + dense:
        assert np.all(p.capabilities == np.round(p.capabilities)) and np.all(p.requirement == np.round(p.requirement))
        assert np.all((p.requirement >= 5) & (p.requirement <= 50))
        assert np.all(p.capabilities <= p.requirement)  # (5.9); (5.10) is checked by Problem


def test_generator_redraws_rows_that_break_5_10():
    inst = random_instance(np.random.default_rng(1), 400, 2, epsilon=0.3, gamma=1, big_gamma=1)
    assert inst.redrawn > 0  # w^tau = (1, 1): a row (1, 1) has probability 0.49
    with pytest.raises(ValueError):
        random_instance(np.random.default_rng(1), 4, 2, epsilon=0.0, gamma=1, big_gamma=1)


def test_generator_is_deterministic():
    a = random_instance(np.random.default_rng(7), 20, 5, epsilon=0.5).problem
    b = random_instance(np.random.default_rng(7), 20, 5, epsilon=0.5).problem
    assert np.array_equal(a.capabilities, b.capabilities) and np.array_equal(a.requirement, b.requirement)
