"""Heterogeneity of a multi-agent system, (5.3)-(5.5), and of a coalition, (5.17)-(5.21).

Log base: natural (nats), as MATLAB's ``log``; the base scales E and H by a constant
factor (1 / ln b) and changes no trend.

(5.18) defines d_ij^2 as the mean *squared* difference of the two capability vectors;
(5.19) rewrites it as (1/M) ||w^{c_i} - w^{c_j}|| (the norm, not its square) and (5.20)-
(5.21) carry the unsquared norm on. The two agree only when every difference vector has
norm 0 or 1. We implement the definition (5.18): Q is then Rao's quadratic entropy (5.4)
with that d_ij^2, and (5.21) becomes

    H(C) = n ln N / (N^3 M) * sum_i sum_j ||w^{c_i} - w^{c_j}||^2.

:func:`heterogeneity_as_printed` is (5.21) with the printed unsquared norm, for the test
that shows the difference.
"""

from __future__ import annotations

import numpy as np


def entropy(p) -> float:
    """E (5.3): -sum_i p_i ln p_i over the members' probabilities (0 ln 0 = 0)."""
    p = np.asarray(p, dtype=float)
    p = p[p > 0]
    return float(-np.sum(p * np.log(p)))


def rao_quadratic_entropy(p, d2) -> float:
    """Q (5.4): sum_i sum_j p_i p_j d_ij^2 with ``d2`` the matrix of d_ij^2."""
    p = np.asarray(p, dtype=float)
    return float(p @ np.asarray(d2, dtype=float) @ p)


def heterogeneity(p, d2) -> float:
    """H (5.5) = E Q."""
    return entropy(p) * rao_quadratic_entropy(p, d2)


def squared_distances(vectors) -> np.ndarray:
    """d_ij^2 (5.18): (1/M) sum_k (w^{c_i}_k - w^{c_j}_k)^2, shape (n, n)."""
    V = np.asarray(vectors, dtype=float)
    if V.ndim != 2:
        raise ValueError("capability vectors must be a 2-D array (members x resources)")
    sq = np.sum(V * V, axis=1)
    d2 = (sq[:, None] + sq[None, :] - 2.0 * V @ V.T) / V.shape[1]
    np.fill_diagonal(d2, 0.0)
    return np.maximum(d2, 0.0)  # rounding of the expansion can leave -1e-16


def coalition_entropy(n: int, n_agents: int) -> float:
    """E (5.17) = (n / N) ln N: n members, each chosen with p_i = 1/N."""
    return n / n_agents * np.log(n_agents) if n else 0.0


def coalition_heterogeneity(vectors, n_agents: int) -> float:
    """H (5.21) of the coalition whose members have capability ``vectors`` (n x M), (5.18) read.

    Parameters
    ----------
    vectors : array, shape (n, M)
        w^{c_1}..w^{c_n}.
    n_agents : int
        N, the number of agents the coalition was drawn from (p_i = 1/N).
    """
    V = np.asarray(vectors, dtype=float)
    n = V.shape[0]
    if n == 0:
        return 0.0
    q = float(squared_distances(V).sum()) / n_agents**2  # (5.4) with p_i = 1/N
    return coalition_entropy(n, n_agents) * q


def heterogeneity_as_printed(vectors, n_agents: int) -> float:
    """(5.21) as printed: the unsquared norm ||w^{c_i} - w^{c_j}||. Not (5.18); for comparison."""
    V = np.asarray(vectors, dtype=float)
    n, m = V.shape
    if n == 0:
        return 0.0
    norms = np.linalg.norm(V[:, None, :] - V[None, :, :], axis=2)
    return float(n * np.log(n_agents) / (n_agents**3 * m) * norms.sum())
