"""The exact optimum Algorithm 5.2 is measured against: a minimum-cardinality coalition.

A 0/1 program with ``scipy.optimize.milp`` (HiGHS), x_i = 1 when a_i is in C:

1. minimize sum_i x_i subject to W^A^T x >= w^tau ((5.13)), giving c*;
2. among the coalitions of c* agents, minimize the surplus w = sum_j (w^C_j - w^tau_j) /
   w^tau_j (the coalition weight of Sec. 5.4): two solves rather than one weighted sum,
   because the weight that keeps a sum lexicographic (< 1 / (N M)) is below HiGHS's
   feasibility tolerance at N = 1000, M = 50.

The heuristic's optimality gap is c_heuristic - c* (agents), and the surplus beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp

from mission.coalition.model import InfeasibleTask, Problem


@dataclass(frozen=True)
class ExactResult:
    """The optimum, or the best found within the time limit.

    Attributes
    ----------
    members : tuple of int
        Agent indices, ascending.
    proven : bool
        True when HiGHS proved both stages optimal (no time limit hit).
    lower_bound : float
        HiGHS's bound on the minimum cardinality (equals len(members) when proven).
    seconds : float
        Wall time of both stages.
    """

    members: tuple[int, ...]
    proven: bool
    lower_bound: float
    seconds: float


def _solve(c, A, lower, integrality, time_limit, node_limit):
    constraints = [LinearConstraint(A_, lo, np.inf) if hi is None else LinearConstraint(A_, lo, hi)
                   for A_, lo, hi in lower]
    options = {"disp": False, "mip_rel_gap": 1e-9}
    if time_limit is not None:
        options["time_limit"] = time_limit
    if node_limit is not None:
        options["node_limit"] = node_limit
    return milp(c, constraints=constraints, integrality=integrality, bounds=Bounds(0, 1), options=options)


def minimum_coalition(problem: Problem, time_limit_s: float | None = 60.0,
                      node_limit: int | None = None) -> ExactResult:
    """The minimum-cardinality coalition, ties broken by least surplus.

    ``time_limit_s`` bounds the wall time (CLI, benchmark); inside a simulation and in the
    sweeps use ``time_limit_s=None`` and a ``node_limit``, which HiGHS applies
    deterministically, so that the answer never depends on the machine's load.

    Raises
    ------
    InfeasibleTask
        When (5.14) fails (Proposition 5.2).
    """
    if problem.uncovered():
        raise InfeasibleTask(problem)
    start = time.perf_counter()
    W, w = problem.capabilities, problem.requirement
    n = problem.n_agents
    integrality = np.ones(n)
    cover = (W.T, w, None)
    first = _solve(np.ones(n), W.T, [cover], integrality, time_limit_s, node_limit)
    if first.x is None:
        raise RuntimeError(f"MILP found no coalition: {first.message}")
    x1 = np.round(first.x)
    count = int(x1.sum())
    bound = float(getattr(first, "mip_dual_bound", count) or count)
    proven = first.status == 0
    left = None if time_limit_s is None else max(time_limit_s - (time.perf_counter() - start), 1.0)
    # stage 2: exactly `count` agents, least relative surplus (its constant part dropped)
    second = _solve((W / w).sum(axis=1), W.T, [cover, (np.ones((1, n)), count, count)], integrality, left,
                    node_limit)
    x = np.round(second.x) if second.x is not None else x1
    proven = proven and second.status == 0
    members = tuple(int(i) for i in np.flatnonzero(x > 0.5))
    return ExactResult(members, proven, bound, time.perf_counter() - start)
