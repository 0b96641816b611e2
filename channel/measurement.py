"""One step of the RF measurement update: every pair, every antenna, the graph.

This is the pure core the channel service runs each bus step: antenna placement from
the bodies' poses, shadowing, per-antenna RSS (3.16)-(3.20), diversity (3.21), aggregate
RSS (3.19) and the connectivity graph (3.22)-(3.24).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from channel.antenna import RadioBatch, antenna_geometry
from channel.cutoff import (KeptPairs, PairShadowing, cutoff_distances, cutoff_is_on,
                            kept_aggregate, kept_pair_rss, scatter_per_antenna,
                            transmit_selection)
from channel.network import Connectivity, connectivity, connectivity_of_pairs
from channel.params import AntennaParams, RfParams
from channel.rf import aggregate_rss, diversity, neighbours
from channel.rf_kernel import AntennaIndex, distinct_pair_rss, rss_per_antenna
from channel.shadowing import draw_distinct_shadowing, evolve_distinct_shadowing


@dataclass(frozen=True)
class RfMeasurement:
    """RF measurements of one step.

    Attributes
    ----------
    rss_per_antenna : dBW, shape (N, N, 4), ``[rx, tx, rx antenna]``.
    pair_rss : RSS_{n_i,n_j} after selection diversity, dBW, shape (N, N), (3.20)-(3.21).
    best_antenna : 0-based receive antenna chosen per pair, shape (N, N).
    aggregate_per_antenna : aggregate RSS per antenna, dBW, shape (N, 4), (3.19)/(3.27).
    aggregate : aggregate RSS after diversity, dBW, shape (N,), (3.28).
    shadowing_db : the chi used, dB, float32, on distinct antennas, shape (M, M) with
        M = 4 N_directional + N_omni (:class:`channel.rf_kernel.AntennaIndex`); the state
        for correlated shadowing. Expand with ``chi[np.ix_(index.slot, index.slot)]``.
        With the cutoff (``rf.cutoff_sigmas`` finite) a
        :class:`channel.cutoff.PairShadowing` on the kept pairs instead (None if sigma = 0).
    graph : connectivity graph, (3.22)-(3.24).
    link_allowed : pairs mutually in each other's vicinity (3.15), bool, (N, N), when the
        vicinity gates the edges (``rf.vicinity_gates_links``), else None.
    """

    rss_per_antenna: np.ndarray
    pair_rss: np.ndarray
    best_antenna: np.ndarray
    aggregate_per_antenna: np.ndarray
    aggregate: np.ndarray
    shadowing_db: np.ndarray
    graph: Connectivity
    link_allowed: np.ndarray | None = None


def measure_rf(radios: RadioBatch, rf: RfParams, antenna: AntennaParams,
               rng: np.random.Generator,
               previous_shadowing_db: np.ndarray | PairShadowing | None = None,
               rho: float | np.ndarray = 0.0,
               vicinity_m: float | np.ndarray | None = None) -> RfMeasurement:
    """Full RF measurement update for one step.

    Parameters
    ----------
    radios : poses and radio kinds of every radio-carrying body.
    rf, antenna : parameters (e.g. ``load_rf("rf_table_3_1")``, ``load_antenna()``).
    rng : seeded generator of the channel participant.
    previous_shadowing_db : last step's chi for correlated shadowing
        (``RfMeasurement.shadowing_db``), or None.
    rho : correlation with the previous chi, scalar or per node pair, (N, N) or
        (N, 1, N, 1) (see :mod:`channel.shadowing`); ignored without ``previous_shadowing_db``.
    vicinity_m : delta_{n_i} of (3.15) per node, m, shape (N,), or a scalar; ``None``:
        ``rf.vicinity_m`` for every node. It bounds the aggregate (3.19) and, with
        ``rf.vicinity_gates_links``, the edges of (3.22) (both ends in each other's vicinity).
    """
    directional = radios.directional
    if cutoff_is_on(rf):
        return _measure_kept_pairs(radios, rf, antenna, rng, previous_shadowing_db, rho,
                                   rf.vicinity_m if vicinity_m is None else vicinity_m)
    index = AntennaIndex.of(directional)
    m = index.size
    if rf.shadowing_sigma_db <= 0.0:
        chi = None
    elif previous_shadowing_db is None:
        chi = draw_distinct_shadowing(rng, m, rf.shadowing_sigma_db)
    else:
        if previous_shadowing_db.shape != (m, m):
            raise ValueError(f"previous shadowing has shape {previous_shadowing_db.shape}, "
                             f"expected {(m, m)} for this batch's antennas")
        chi = evolve_distinct_shadowing(previous_shadowing_db, rng, rf.shadowing_sigma_db,
                                        index.pair_values(rho))
    geometry = antenna_geometry(radios, antenna)
    per_antenna = rss_per_antenna(distinct_pair_rss(geometry, index, rf, antenna, chi), index)
    best, best_k = diversity(per_antenna)
    vicinity = neighbours(radios.positions, rf.vicinity_m if vicinity_m is None else vicinity_m,
                          rf.vicinity_horizontal)
    agg_k = aggregate_rss(per_antenna, vicinity)
    agg, _ = diversity(agg_k)
    if chi is None:
        chi = np.zeros((m, m), np.float32)
    allowed = (vicinity & vicinity.T) if rf.vicinity_gates_links else None
    return RfMeasurement(per_antenna, best, best_k, agg_k, agg, chi,
                         connectivity(best, rf.rss_threshold_db, allowed), allowed)


def _measure_kept_pairs(radios: RadioBatch, rf: RfParams, antenna: AntennaParams,
                        rng: np.random.Generator, previous: PairShadowing | None,
                        rho: float | np.ndarray, vicinity_m: float | np.ndarray) -> RfMeasurement:
    """:func:`measure_rf` with the sensitivity cutoff (decision 22, :mod:`channel.cutoff`).

    Only the node pairs a k-d tree finds within :func:`channel.cutoff.cutoff_distances`
    are evaluated, by the float64 model; every other pair is ``-inf`` (no link, not in the
    aggregate). Outputs have the shapes of the full model's.
    """
    n = radios.positions.shape[0]
    directional = radios.directional
    pairs = KeptPairs.within(radios.positions, directional,
                             cutoff_distances(rf, antenna, rf.cutoff_sigmas))
    chi = None
    if rf.shadowing_sigma_db > 0.0:
        chi = PairShadowing.draw(rng, pairs, directional, rf.shadowing_sigma_db, previous, rho)
    at_first, at_second = transmit_selection(
        kept_pair_rss(antenna_geometry(radios, antenna), pairs, rf, antenna, chi))
    per_antenna, best, best_k = scatter_per_antenna(at_first, at_second, pairs, n)
    agg_k, near = kept_aggregate(at_first, at_second, pairs, radios.positions, vicinity_m,
                                 rf.vicinity_horizontal)
    agg, _ = diversity(agg_k)
    allowed = None
    both = near[0] & near[1] if rf.vicinity_gates_links else None
    if both is not None:
        allowed = np.zeros((n, n), bool)
        allowed[pairs.first[both], pairs.second[both]] = True
        allowed |= allowed.T
    graph = connectivity_of_pairs(n, pairs.first, pairs.second, best, rf.rss_threshold_db, both)
    return RfMeasurement(per_antenna, best, best_k, agg_k, agg, chi, graph, allowed)
