"""The coalition formation problem of Sec. 5.2: task vector, capability matrix, coalition.

Equation numbers refer to the dissertation (P. J. Cruz, "Exploiting Heterogeneity in
Networks of Aerial and Ground Robotic Agents", University of New Mexico), Chapter 5.
A :class:`Problem` holds the task's requirement vector w^tau (5.6) and the capability
matrix W^A (5.8), one row per agent (5.7), checked against (5.6), (5.9) and (5.10) when
it is made, so every algorithm downstream can rely on them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class CoalitionInputError(ValueError):
    """A task or fleet that breaks the assumptions of Sec. 5.2; the message is one line."""


@dataclass(frozen=True)
class Problem:
    """A task and a set of agents (Problem 5.1).

    Attributes
    ----------
    requirement : ndarray, shape (M,)
        w^tau (5.6): amount of each resource the task needs, every entry > 0.
    capabilities : ndarray, shape (N, M)
        W^A (5.8): row i is w^{a_i} (5.7), 0 <= W[i, j] <= w^tau_j (5.9), and every row has
        some W[i, j] < w^tau_j (5.10).
    agents : tuple of str
        Names of the N agents (default a1..aN).
    resources : tuple of str
        Names of the M resources (default r1..rM).
    """

    requirement: np.ndarray
    capabilities: np.ndarray
    agents: tuple[str, ...] = field(default=())
    resources: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        w = np.asarray(self.requirement, dtype=float)
        W = np.asarray(self.capabilities, dtype=float)
        if w.ndim != 1 or w.size == 0:
            raise CoalitionInputError("the task's requirement vector w^tau (5.6) must be a non-empty vector")
        if W.ndim != 2 or W.shape[0] == 0 or W.shape[1] != w.size:
            raise CoalitionInputError(
                f"the capability matrix W^A (5.8) must have one row per agent and {w.size} columns "
                f"(one per resource), got shape {W.shape}")
        agents = tuple(self.agents) or tuple(f"a{i + 1}" for i in range(W.shape[0]))
        resources = tuple(self.resources) or tuple(f"r{j + 1}" for j in range(w.size))
        if len(agents) != W.shape[0] or len(set(agents)) != len(agents):
            raise CoalitionInputError(f"{len(agents)} agent names for {W.shape[0]} agents, or a name repeated")
        if len(resources) != w.size or len(set(resources)) != len(resources):
            raise CoalitionInputError(f"{len(resources)} resource names for {w.size} resources, or a name repeated")
        if not np.all(np.isfinite(w)) or not np.all(np.isfinite(W)):
            raise CoalitionInputError("requirements and capabilities must be finite numbers")
        bad = np.flatnonzero(w <= 0)
        if bad.size:
            raise CoalitionInputError(
                f"resource {resources[bad[0]]!r}: the task must require a positive amount (5.6), got {w[bad[0]]:g}")
        below = np.argwhere(W < 0)
        if below.size:
            i, j = below[0]
            raise CoalitionInputError(
                f"agent {agents[i]!r}, resource {resources[j]!r}: capability {W[i, j]:g} < 0 breaks (5.9)")
        above = np.argwhere(W > w)
        if above.size:
            i, j = above[0]
            raise CoalitionInputError(
                f"agent {agents[i]!r}, resource {resources[j]!r}: capability {W[i, j]:g} exceeds the "
                f"requirement {w[j]:g}, breaks (5.9)")
        alone = np.flatnonzero(np.all(W >= w, axis=1))
        if alone.size:
            raise CoalitionInputError(
                f"agent {agents[alone[0]]!r} covers every requirement alone, breaks (5.10)")
        w.setflags(write=False)
        W.setflags(write=False)
        object.__setattr__(self, "requirement", w)
        object.__setattr__(self, "capabilities", W)
        object.__setattr__(self, "agents", agents)
        object.__setattr__(self, "resources", resources)

    @property
    def n_agents(self) -> int:
        return self.capabilities.shape[0]

    @property
    def n_resources(self) -> int:
        return self.requirement.size

    def total(self) -> np.ndarray:
        """w^A: the capability vector of the whole set of agents (Remark 5.1)."""
        return self.capabilities.sum(axis=0)

    def uncovered(self) -> list[int]:
        """Resources j with w^A_j < w^tau_j: empty exactly when a coalition exists (Prop. 5.2)."""
        return [int(j) for j in np.flatnonzero(self.total() < self.requirement)]

    def names(self, members) -> tuple[str, ...]:
        return tuple(self.agents[i] for i in members)


def coalition_vector(problem: Problem, members) -> np.ndarray:
    """w^C (5.11)-(5.12): the sum of the members' capability vectors."""
    members = list(members)
    if not members:
        return np.zeros(problem.n_resources)
    return problem.capabilities[members].sum(axis=0)


def insufficiency(problem: Problem, members) -> np.ndarray:
    """w^{tau,C} (5.15)-(5.16): what the task still lacks, 0 where C already has enough."""
    return np.maximum(problem.requirement - coalition_vector(problem, members), 0.0)


def executes(problem: Problem, members) -> bool:
    """Definition 5.12, (5.13): C can execute the task iff w^C_j >= w^tau_j for every j."""
    return bool(np.all(coalition_vector(problem, members) >= problem.requirement))


def surplus(problem: Problem, members) -> float:
    """The coalition weight w of Sec. 5.4: sum_j (w^C_j - w^tau_j) / w^tau_j."""
    w = problem.requirement
    return float(np.sum((coalition_vector(problem, members) - w) / w))


class InfeasibleTask(Exception):
    """No coalition can execute the task (Proposition 5.2): some resource is short even with all agents."""

    def __init__(self, problem: Problem) -> None:
        self.resources = problem.uncovered()
        total = problem.total()
        j = self.resources[0]
        self.message = (
            f"infeasible task: no coalition can cover resource {problem.resources[j]!r} "
            f"(all {problem.n_agents} agents together have {total[j]:g}, the task needs "
            f"{problem.requirement[j]:g}; Proposition 5.2)"
            + (f"; also short: {', '.join(repr(problem.resources[k]) for k in self.resources[1:])}"
               if len(self.resources) > 1 else ""))
        super().__init__(self.message)
