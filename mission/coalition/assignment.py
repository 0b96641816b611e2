"""The bipartite graph of Sec. 5.3 and its maximum-weight matching (Algorithm 5.1).

The graph G = (R u A, E, W) has an edge [a_i r_j] of weight W^A(i, j) wherever that entry
is positive (Proposition 5.1: it is bipartite). Algorithm 5.1 is the Hungarian method on
a square matrix: it pads the smaller side with D = |N - M| dummy vertices (lines 4-5).
``scipy.optimize.linear_sum_assignment`` solves the rectangular problem directly (it
assigns every vertex of the smaller side), which is the padded problem with zero-weight
dummies minus the dummy pairs; :func:`padded_matching` is the padded form, kept for the
test that shows the two agree (``tests/test_coalition_assignment.py``).

Algorithm 5.1 line 21 prints Delta = min over a_i in S, r_j *in* T; the Hungarian update
takes the minimum slack over r_j *not in* T (over T every edge of the alternating tree is
tight and the minimum would be 0, so the labels would never change). scipy's solver is
the shortest-augmenting-path form of the same method, with that reading built in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class BipartiteGraph:
    """G = (V, E, W) of Sec. 5.3 over N agents and M resources.

    Attributes
    ----------
    weights : ndarray, shape (N, M)
        W^A with zeros where there is no edge.
    edges : tuple of (int, int)
        [a_i r_j] for every W^A(i, j) > 0, row-major order.
    """

    weights: np.ndarray
    edges: tuple[tuple[int, int], ...]

    @classmethod
    def of(cls, capabilities: np.ndarray) -> BipartiteGraph:
        W = np.asarray(capabilities, dtype=float)
        return cls(W, tuple((int(i), int(j)) for i, j in np.argwhere(W > 0)))

    def is_bipartite(self) -> bool:
        """Proposition 5.1: every edge joins an agent (row) to a resource (column)."""
        n, m = self.weights.shape
        return all(0 <= i < n and 0 <= j < m for i, j in self.edges)


def max_weight_matching(weights: np.ndarray) -> list[tuple[int, int]]:
    """Maximum-weight matching M of the bipartite graph of ``weights`` (agents x resources).

    Returns only edges of G (positive weight), as (agent, resource) pairs sorted by
    resource: an assignment pair of weight 0 is not an edge, and keeping it would put an
    agent already in the coalition back into M (Algorithm 5.2, line 5).
    """
    W = np.asarray(weights, dtype=float)
    if W.size == 0:
        return []
    rows, cols = linear_sum_assignment(W, maximize=True)
    pairs = [(int(i), int(j)) for i, j in zip(rows, cols) if W[i, j] > 0]
    return sorted(pairs, key=lambda p: p[1])


def padded_matching(weights: np.ndarray) -> list[tuple[int, int]]:
    """Algorithm 5.1 as printed: pad to n x n with zero-weight dummies, solve, drop dummies.

    For the equivalence test only; :func:`max_weight_matching` is the one in use.
    """
    W = np.asarray(weights, dtype=float)
    n = max(W.shape)
    square = np.zeros((n, n))
    square[: W.shape[0], : W.shape[1]] = W
    rows, cols = linear_sum_assignment(square, maximize=True)
    pairs = [(int(i), int(j)) for i, j in zip(rows, cols)
             if i < W.shape[0] and j < W.shape[1] and W[i, j] > 0]
    return sorted(pairs, key=lambda p: p[1])


def matching_weight(weights: np.ndarray, pairs) -> float:
    """Total weight of a matching."""
    W = np.asarray(weights, dtype=float)
    return float(sum(W[i, j] for i, j in pairs))
