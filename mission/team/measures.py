"""The full mission's end-to-end measures: the team's connectivity and the bodies' collisions.

Both are measured by the run's monitor (:mod:`mission.team.timeline`), not by the team:
the connectivity from the channel service's ``net/graph``, the collisions from the
ground-truth ``state/<body>`` keys, which no vehicle of the team could read.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from bridge.schemas.net import GraphReport


def team_connectivity_index(graph: GraphReport, team: Iterable[str]) -> float:
    """Relative connectivity index c (3.24) of the graph induced by ``team``.

    c = rank(L) / (N - 1) with L the Laplacian (3.23) of the team's connectivity matrix
    (3.22), the team's rows and columns of ``graph.matrix``; rank(L) = N minus the number of
    connected components. A team radio the channel does not carry counts as a component of
    its own. 1.0 for a team of one.
    """
    names = list(dict.fromkeys(team))
    if len(names) < 2:
        return 1.0
    index = {n: i for i, n in enumerate(graph.nodes)}
    carried = [index[n] for n in names if n in index]
    missing = len(names) - len(carried)
    sub = graph.matrix[np.ix_(carried, carried)] if carried else np.zeros((0, 0), dtype=np.uint8)
    components = connected_components(csr_matrix(sub), directed=False)[0] if carried else 0
    return (len(names) - (components + missing)) / (len(names) - 1)


class CollisionCounter:
    """Counts collisions: a pair of bodies whose centres come closer than ``distance_m``.

    One approach is one collision, however long the pair stays that close (a rising edge of
    the pair's "closer than" flag); pairs are counted from the first step both are known.

    Parameters
    ----------
    distance_m : float
        Centre-to-centre distance below which two bodies touch, m.
    """

    def __init__(self, distance_m: float) -> None:
        self.distance_m = distance_m
        self.names: list[str] = []
        self.close = np.zeros((0, 0), dtype=bool)
        self.count = 0
        self.pairs: dict[tuple[str, str], int] = {}
        self.closest_m = np.inf
        self.closest_pair: tuple[str, str] | None = None

    def observe(self, positions: Mapping[str, np.ndarray]) -> None:
        """One step's positions, m, ENU, body -> shape (3,)."""
        names = sorted(positions)
        if names != self.names:
            grown = np.zeros((len(names), len(names)), dtype=bool)
            old = {n: i for i, n in enumerate(self.names)}
            keep = [(i, old[n]) for i, n in enumerate(names) if n in old]
            for i, a in keep:
                for j, b in keep:
                    grown[i, j] = self.close[a, b]
            self.names, self.close = names, grown
        if len(names) < 2:
            return
        p = np.array([positions[n] for n in names], dtype=float)
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
        np.fill_diagonal(d, np.inf)
        close = d < self.distance_m
        new = np.argwhere(np.triu(close & ~self.close, 1))
        for i, j in new:
            pair = (names[i], names[j])
            self.pairs[pair] = self.pairs.get(pair, 0) + 1
        self.count += len(new)
        self.close = close
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if d[i, j] < self.closest_m:
            self.closest_m, self.closest_pair = float(d[i, j]), tuple(sorted((names[i], names[j])))
