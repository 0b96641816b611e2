"""Connectivity graph of the radio network, (3.22)-(3.24).

The dissertation assumes reciprocal links; an edge here requires both directions to
reach the threshold, so the graph stays undirected even with unequal transmit powers.
rank(L) is computed from the connected components (rank L = N - components, exact for
an undirected graph) instead of a floating-point SVD.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components


@dataclass(frozen=True)
class Connectivity:
    """Network graph at one step.

    Attributes
    ----------
    matrix : connectivity matrix C of (3.22), int8, shape (N, N), symmetric, zero diagonal.
    rank : rank of L.
    index : relative connectivity index c = rank(L) / (N - 1) of (3.24); 1 iff connected.
    labels : connected-component label of each node, shape (N,).
    n_components : number of connected components.
    """

    matrix: np.ndarray
    rank: int
    index: float
    labels: np.ndarray
    n_components: int

    @cached_property
    def laplacian(self) -> np.ndarray:
        """L = diag(delta_i) - C of (3.23), int, shape (N, N); built when first read."""
        return laplacian(self.matrix)


def connectivity_matrix(pair_rss_db: np.ndarray, threshold_db: float | np.ndarray,
                        allowed: np.ndarray | None = None) -> np.ndarray:
    """C_ij = 1 iff i != j and RSS_{n_i,n_j} >= v_ij in both directions, (3.22).

    Parameters
    ----------
    pair_rss_db : RSS of Rx i from Tx j, dB, shape (N, N).
    threshold_db : v, dB, scalar or shape (N, N).
    allowed : pairs that may link at all, bool, (N, N), symmetric (e.g. both ends in each
        other's vicinity (3.15)); None: every pair.
    """
    ok = pair_rss_db >= threshold_db
    if allowed is not None:
        ok &= allowed
    c = (ok & ok.T).astype(np.int8)
    np.fill_diagonal(c, 0)
    return c


def laplacian(matrix: np.ndarray) -> np.ndarray:
    """Graph Laplacian L = diag(delta_i) - C with delta_i = sum_j C_ij, (3.23)."""
    c = matrix.astype(np.int64)
    return np.diag(c.sum(axis=1)) - c


def components(matrix: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of an undirected graph: (count, label per node)."""
    n = matrix.shape[0]
    if n == 0:
        return 0, np.zeros(0, dtype=np.int64)
    if n > 64:  # large graphs: scipy on a sparse matrix (its dense-input path is slow)
        return _sparse_components(csr_matrix(matrix))
    # small graphs: transitive closure by repeated squaring of (C + I): at most ceil(log2 N) + 1
    # products of an N x N matrix, cheaper than scipy's call overhead for N <= 64
    reach = (matrix != 0) | np.eye(n, dtype=bool)
    while True:
        r = reach.astype(np.float32)
        grown = (r @ r) > 0.0
        if np.array_equal(grown, reach):
            break
        reach = grown
    labels = reach.argmax(axis=1)  # smallest node index in each component
    return int(np.count_nonzero(labels == np.arange(n))), labels


def _sparse_components(graph: csr_matrix) -> tuple[int, np.ndarray]:
    """:func:`components` of a sparse graph, each labelled by its smallest node index."""
    n = graph.shape[0]
    count, labels = connected_components(graph, directed=False)
    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    return int(count), first[labels]


def connectivity_of_pairs(n: int, first: np.ndarray, second: np.ndarray,
                          pair_rss_db: np.ndarray, threshold_db: float,
                          allowed: np.ndarray | None = None) -> Connectivity:
    """:func:`connectivity` when only the pairs (first[p], second[p]) can link (i < j).

    Used by the sensitivity cutoff (decision 22): every other pair is below v, so the
    edges, (3.22) on those pairs, and the components come from the pair list, without a
    pass over the N x N matrix. ``pair_rss_db`` is (N, N) as in :func:`connectivity`;
    ``allowed`` per pair, bool (P,), or None.
    """
    linked = (pair_rss_db[first, second] >= threshold_db) & (pair_rss_db[second, first] >= threshold_db)
    if allowed is not None:
        linked &= allowed
    i, j = first[linked], second[linked]
    c = np.zeros((n, n), np.int8)
    c[i, j] = 1
    c[j, i] = 1
    if n <= 64:
        count, labels = components(c)
    else:
        count, labels = _sparse_components(csr_matrix((np.ones(i.size, np.int8), (i, j)), shape=(n, n)))
    rank = n - count
    return Connectivity(c, rank, relative_connectivity_index(rank, n), labels, count)


def relative_connectivity_index(rank: int, n_nodes: int) -> float:
    """c = rank(L) / (|M| - 1), (3.24); |M| - 1 = N + M in the dissertation."""
    return float(rank) / (n_nodes - 1) if n_nodes > 1 else 1.0


def connectivity(pair_rss_db: np.ndarray, threshold_db: float | np.ndarray,
                 allowed: np.ndarray | None = None) -> Connectivity:
    """Build C, L, rank(L), c and the components from per-pair RSS, (3.22)-(3.24)."""
    c = connectivity_matrix(pair_rss_db, threshold_db, allowed)
    n = c.shape[0]
    count, labels = components(c)
    rank = n - count
    return Connectivity(c, rank, relative_connectivity_index(rank, n), labels, count)
