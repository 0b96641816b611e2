"""Algorithm 5.2: build a coalition from successive maximum-weight matchings.

Our reading of the printed algorithm (docs/coalition.md, "Decisions"):

* **Header.** It writes A = {a_1, ..., a_M}; the agents are a_1..a_N (Sec. 5.2).
* **Line 10**, ``j <- argmax w^tau``, is a constant: w^tau never changes, so every pass of
  the inner loop would pick the same resource. The text says the algorithm "select[s]
  iteratively a_i that is assigned to the resource with the maximum requirement value in
  the vector w^tau according to the matching M": we take the argmax of w^tau_j over the
  resources r_j *still matched in M* (ties: the lower index), so each pass takes the next
  pair of M in decreasing order of requirement.
* **Line 17**, ``M <- M - {a_i}``, sits inside ``if a_i not in C``: a pair whose agent is
  already in C is never removed and the inner loop never ends. We remove the pair (a_i, r_j)
  in both branches. With only real edges in M (weight > 0, :func:`max_weight_matching`)
  and the rows of C zeroed (line 5), an agent of M is never already in C, so the branch is
  never taken; we keep the check as printed.
* **Lines 18-19**, ``else C <- {}``, belong to the ``if`` of line 1: when (5.14) fails no
  coalition exists (Proposition 5.2); we raise :class:`InfeasibleTask` naming the resources
  instead of returning an empty set that reads like an answer.

Termination: while w^{tau,C} != 0 and (5.14) holds, some agent outside C has a positive
entry on a resource still short (w^A_j >= w^tau_j > w^C_j), so the zeroed matrix has a
positive entry, the maximum-weight matching has at least one edge, and each outer pass adds
at least one agent: at most N passes, each one ``linear_sum_assignment`` on N x M.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.coalition.assignment import max_weight_matching
from mission.coalition.model import InfeasibleTask, Problem


@dataclass(frozen=True)
class BuildTrace:
    """The coalition and how it was built.

    Attributes
    ----------
    members : tuple of int
        Agent indices in the order they joined C.
    matchings : int
        Number of maximum-weight matchings computed (outer passes of Algorithm 5.2).
    """

    members: tuple[int, ...]
    matchings: int


def build_coalition(problem: Problem) -> BuildTrace:
    """Algorithm 5.2 on ``problem``.

    Raises
    ------
    InfeasibleTask
        When (5.14) fails: some resource is short even with every agent.
    """
    if problem.uncovered():  # line 1, (5.14)
        raise InfeasibleTask(problem)
    W0 = problem.capabilities
    w_tau = problem.requirement
    in_c = np.zeros(problem.n_agents, dtype=bool)
    members: list[int] = []
    have = np.zeros(problem.n_resources)
    lack = w_tau.copy()  # w^{tau,C} (5.15)-(5.16), line 3
    matchings = 0
    while np.any(lack > 0):  # line 4
        W = W0.copy()
        W[in_c, :] = 0.0  # line 5
        W[:, lack <= 0] = 0.0  # line 6
        pending = dict((j, i) for i, j in max_weight_matching(W))  # lines 7-8: r_j -> a_i
        matchings += 1
        if not pending:  # cannot happen under (5.14), see the module docstring
            raise AssertionError("Algorithm 5.2: empty matching while the task is short")
        while pending:  # line 9
            j = max(pending, key=lambda r: (w_tau[r], -r))  # line 10, over the pairs left in M
            i = pending.pop(j)  # lines 11 and 17
            if not in_c[i]:  # line 12
                in_c[i] = True
                members.append(i)  # line 13
                have += W0[i]  # line 14, (5.11)-(5.12)
                lack = np.maximum(w_tau - have, 0.0)  # line 15, (5.16)
                if not np.any(lack > 0):  # line 16
                    break
    return BuildTrace(tuple(members), matchings)
