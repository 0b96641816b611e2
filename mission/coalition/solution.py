"""A coalition with the figures of Sec. 5.4: cardinality c, weight (surplus) w, heterogeneity H."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.coalition.building import build_coalition
from mission.coalition.exact import minimum_coalition
from mission.coalition.heterogeneity import coalition_heterogeneity
from mission.coalition.model import Problem, coalition_vector, executes, surplus


@dataclass(frozen=True)
class Solution:
    """A coalition C of ``problem`` that executes the task, (5.13).

    Attributes
    ----------
    members : tuple of int
        Agent indices in the order they joined (Algorithm 5.2) or ascending (MILP).
    vector : ndarray, shape (M,)
        w^C (5.11)-(5.12).
    surplus : float
        w = sum_j (w^C_j - w^tau_j) / w^tau_j (Sec. 5.4).
    heterogeneity : float
        H (5.21) with d_ij^2 of (5.18), natural log.
    """

    problem: Problem
    members: tuple[int, ...]
    vector: np.ndarray
    surplus: float
    heterogeneity: float

    @classmethod
    def of(cls, problem: Problem, members) -> Solution:
        members = tuple(int(i) for i in members)
        if not executes(problem, members):
            raise AssertionError(f"coalition {problem.names(members)} does not execute the task (5.13)")
        return cls(problem, members, coalition_vector(problem, members), surplus(problem, members),
                   coalition_heterogeneity(problem.capabilities[list(members)], problem.n_agents))

    @property
    def cardinality(self) -> int:
        return len(self.members)

    @property
    def names(self) -> tuple[str, ...]:
        return self.problem.names(self.members)

    def as_dict(self) -> dict:
        p = self.problem
        return {
            "members": list(self.names),
            "cardinality": self.cardinality,
            "capability_vector": {r: float(v) for r, v in zip(p.resources, self.vector)},
            "requirement": {r: float(v) for r, v in zip(p.resources, p.requirement)},
            "surplus": self.surplus,
            "heterogeneity": self.heterogeneity,
        }


def heuristic(problem: Problem) -> Solution:
    """Algorithm 5.2 (raises InfeasibleTask under Proposition 5.2)."""
    return Solution.of(problem, build_coalition(problem).members)


def optimum(problem: Problem, time_limit_s: float | None = 60.0,
            node_limit: int | None = None) -> tuple[Solution, bool]:
    """The minimum-cardinality, least-surplus coalition; and whether HiGHS proved it.

    Deterministic runs (sweeps, the planner) pass ``time_limit_s=None`` and a ``node_limit``.
    """
    exact = minimum_coalition(problem, time_limit_s, node_limit)
    return Solution.of(problem, exact.members), exact.proven
