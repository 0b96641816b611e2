"""The sensitivity cutoff: the RF model evaluated only on node pairs that can matter.

A pair of nodes farther apart than the distance at which (3.16)/(4.35) cannot reach the
sensitivity v of (3.22), even with both antennas at their peak gain and a shadowing draw
k sigma above its mean, is not evaluated: it is reported as "no link", ``-inf`` RSS, left
out of the aggregate (3.19). The pairs within reach are found with a k-d tree
(:class:`scipy.spatial.cKDTree`), so the cost grows with the neighbours, not with N^2.

Bound. With every other term at its maximum, a cut antenna pair reaches v only if its
chi exceeds k sigma: probability Q(k). A node pair has ``n_i n_j`` distinct antenna pairs
(16, 4 or 1, decision 5), so a cut pair would have been above v (in either direction) with
probability at most ``n_i n_j Q(k)`` per step: 4.6e-6 for two quadrotors at k = 5. With
sigma = 0 the cutoff is exact.

Shadowing on the kept pairs is held per node pair, padded to (4, 4) antennas
(:class:`PairShadowing`); one standard normal per distinct antenna pair, drawn in the
order of the sorted pair keys. A pair kept at consecutive steps evolves by the
Gauss-Markov rule of :mod:`channel.shadowing`; a pair entering the kept set gets a fresh
draw (its stationary distribution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import ndtr

from channel.antenna import N_ANTENNAS, AntennaGeometry, directional_gain_db
from channel.params import AntennaParams, RfParams
from channel.rf import diversity, path_loss_db, rss_db


def path_loss_inverse_m(loss_db: float, rf: RfParams) -> float:
    """The antenna distance at which :func:`channel.rf.path_loss_db` reaches ``loss_db``, m.

    The two-segment log-distance loss of (3.16)/(4.35) inverted: 20 dB/decade up to
    d_o, 10 alpha dB/decade beyond; 0 where the loss asked for is at or below 0 dB (the
    near-field clamp).
    """
    ref = float(path_loss_db(rf.reference_distance_m, rf))
    if loss_db <= 0.0:
        return 0.0
    slope = 20.0 if loss_db <= ref else 10.0 * rf.path_loss_exponent
    return rf.reference_distance_m * 10.0 ** ((loss_db - ref) / slope)


def cutoff_distances(rf: RfParams, antenna: AntennaParams, k_sigma: float) -> np.ndarray:
    """Node distance beyond which a pair cannot reach v, m, (2, 2) by [directional i, j].

    RSS <= p_TX + G_i,max + G_j,max - PL(d_ant) + k sigma < v once
    ``d_ant > PL^-1(p_TX + G_i,max + G_j,max + k sigma - v)``; antennas sit at most the
    arm length from the body origin, so node distance d >= d_ant - r_i - r_j.
    """
    peak = (rf.omni_gain_db, antenna.peak_gain_dbi)
    arm = (0.0, antenna.arm_length_m)
    table = np.empty((2, 2))
    for a in (0, 1):
        for b in (0, 1):
            budget = (rf.tx_power_dbw + peak[a] + peak[b] + k_sigma * rf.shadowing_sigma_db
                      - rf.rss_threshold_db)
            table[a, b] = path_loss_inverse_m(budget, rf) + arm[a] + arm[b]
    return table


def cut_link_probability(k_sigma: float, sigma_db: float, n_antenna_pairs: int = 16) -> float:
    """Upper bound of the probability that a cut node pair is above v at one step.

    ``n_antenna_pairs`` Q(k) (a union bound over the distinct antenna pairs); 0 without
    shadowing.
    """
    if sigma_db <= 0.0:
        return 0.0
    return min(1.0, n_antenna_pairs * float(ndtr(-k_sigma)))


_WIDER = 1.0 + 1e-9


@dataclass(frozen=True)
class KeptPairs:
    """Node pairs within the cutoff, i < j, sorted by ``key = i * N + j``.

    Attributes
    ----------
    first, second : node indices i and j, shape (P,).
    keys : ``i * N + j``, int64, increasing, shape (P,).
    distance : node distance, m, shape (P,).
    """

    first: np.ndarray
    second: np.ndarray
    keys: np.ndarray
    distance: np.ndarray

    @classmethod
    def within(cls, positions: np.ndarray, directional: np.ndarray,
               distances: np.ndarray) -> KeptPairs:
        """Pairs of ``positions`` (N, 3) closer than ``distances[dir_i, dir_j]``.

        One k-d tree per radio kind, each queried at its own kind pair's distance (a
        hair wider, so the tree's rounding cannot drop a pair the exact test keeps).
        """
        n = positions.shape[0]
        quads, omnis = np.flatnonzero(directional), np.flatnonzero(~directional)
        trees = {True: cKDTree(positions[quads]), False: cKDTree(positions[omnis])}
        nodes = {True: quads, False: omnis}
        found = []
        for kind in (True, False):
            same = trees[kind].query_pairs(distances[int(kind), int(kind)] * _WIDER, output_type="ndarray")
            found.append(nodes[kind][same.reshape(-1, 2)])
        across = trees[True].sparse_distance_matrix(trees[False], distances[1, 0] * _WIDER,
                                                    output_type="ndarray")
        found.append(np.column_stack([quads[across["i"]], omnis[across["j"]]]))
        pairs = np.concatenate(found)
        keys = np.sort(pairs.min(axis=1).astype(np.int64) * n + pairs.max(axis=1))
        first, second = np.divmod(keys, n)
        distance = np.linalg.norm(positions[second] - positions[first], axis=1)
        keep = distance <= distances[directional[first].astype(np.intp),
                                     directional[second].astype(np.intp)]
        return cls(first[keep].astype(np.intp), second[keep].astype(np.intp), keys[keep],
                   distance[keep])

    @classmethod
    def every(cls, n: int) -> KeptPairs:
        """All N (N - 1) / 2 pairs (distances not computed: zeros)."""
        first, second = np.triu_indices(n, 1)
        keys = first.astype(np.int64) * n + second
        return cls(first.astype(np.intp), second.astype(np.intp), keys, np.zeros(keys.shape))


@dataclass(frozen=True)
class PairShadowing:
    """Shadowing chi on the kept node pairs, dB, padded ``[p, k of i, l of j]``, (P, 4, 4).

    An omni node's four padded antennas hold one value (the draws of its slot 0), as in
    :mod:`channel.shadowing`. ``keys`` are those of :class:`KeptPairs`.
    """

    keys: np.ndarray
    chi_db: np.ndarray

    @classmethod
    def draw(cls, rng: np.random.Generator, pairs: KeptPairs, directional: np.ndarray,
             sigma_db: float, previous: PairShadowing | None = None,
             rho: float | np.ndarray = 0.0) -> PairShadowing:
        """chi for ``pairs``: fresh draws, evolved from ``previous`` where a pair persists.

        One ``standard_normal((P, 4, 4))`` per step; ``rho`` is a scalar or per node pair,
        (N, N) or (N, 1, N, 1) (see :mod:`channel.shadowing`).
        """
        p = pairs.keys.shape[0]
        chi = rng.standard_normal((p, N_ANTENNAS, N_ANTENNAS), dtype=np.float32)
        omni_first, omni_second = ~directional[pairs.first], ~directional[pairs.second]
        chi[omni_first] = chi[omni_first][:, :1, :]  # one antenna: its slot 0 everywhere
        chi[omni_second] = chi[omni_second][:, :, :1]
        chi *= np.float32(sigma_db)
        if previous is not None and previous.keys.size and p:
            at = np.minimum(np.searchsorted(previous.keys, pairs.keys), previous.keys.size - 1)
            kept = previous.keys[at] == pairs.keys
            r = np.asarray(rho, dtype=np.float32)
            if r.ndim:
                n = directional.shape[0]
                r = r.reshape(n, n)[pairs.first, pairs.second][kept][:, None, None]
            chi[kept] *= np.sqrt(np.float32(1.0) - r * r)
            chi[kept] += r * previous.chi_db[at[kept]]
        return cls(pairs.keys, chi)

    @classmethod
    def from_distinct(cls, chi_db: np.ndarray, directional: np.ndarray) -> PairShadowing:
        """The pairs' chi from a full-model draw on distinct antennas (M, M), every pair.

        Lets the cutoff and the full model be compared on one shadowing realisation.
        """
        from channel.rf_kernel import AntennaIndex

        pairs = KeptPairs.every(directional.shape[0])
        padded = AntennaIndex.of(directional).slot.reshape(-1, N_ANTENNAS)
        chi = np.asarray(chi_db)[padded[pairs.first][:, :, None], padded[pairs.second][:, None, :]]
        return cls(pairs.keys, chi.astype(np.float32))


def kept_pair_rss(geometry: AntennaGeometry, pairs: KeptPairs, rf: RfParams,
                  antenna: AntennaParams, chi: PairShadowing | None) -> np.ndarray:
    """RSS of the kept pairs, dBW, float64, ``[p, k of i, l of j]``, shape (P, 4, 4).

    :func:`channel.rf.antenna_pair_rss` (the float64 reference of the model) on those
    pairs only: the same pattern (:func:`channel.antenna.directional_gain_db`, evaluated in
    float32, within 1e-5 dB) and (4.35)-(4.36) (:func:`channel.rf.rss_db`). Reciprocal:
    the value is the RSS at antenna k of i from antenna l of j and at l of j from k of i.
    """
    i, j = pairs.first, pairs.second
    pos = np.moveaxis(geometry.positions, -1, 0)  # (3, N, 4): component-major, elementwise below
    bore = np.moveaxis(geometry.boresights, -1, 0)
    offset = pos[:, j][:, :, None, :] - pos[:, i][:, :, :, None]  # (3, P, 4, 4), from i's to j's
    distance = np.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)
    inv = 1.0 / np.maximum(distance, np.finfo(float).tiny)
    # the pattern in float32 (1e-5 dB, as the full model's kernel): half the cost of its arccos
    cos_i = (sum(bore[c, i][:, :, None] * offset[c] for c in range(3)) * inv).astype(np.float32)
    cos_j = (sum(bore[c, j][:, None, :] * offset[c] for c in range(3)) * -inv).astype(np.float32)
    directional = geometry.directional
    g_i = np.where(directional[i][:, None, None], directional_gain_db(cos_i, antenna, out=cos_i),
                   rf.omni_gain_db)
    g_j = np.where(directional[j][:, None, None], directional_gain_db(cos_j, antenna, out=cos_j),
                   rf.omni_gain_db)
    return rss_db(distance, rf, g_j, g_i, 0.0 if chi is None else chi.chi_db)


def transmit_selection(rss: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per receive antenna RSS of the kept pairs, float32, (P, 4) each way (decision 5).

    Returns ``(at_first, at_second)``: at antenna k of i the best over j's antennas, and at
    antenna l of j the best over i's. Elementwise maxima of the four slices (a reduction
    over a length-4 axis is several times slower); the same values as ``max``.
    """
    rss = rss.astype(np.float32)
    at_first = np.maximum(np.maximum(rss[:, :, 0], rss[:, :, 1]), np.maximum(rss[:, :, 2], rss[:, :, 3]))
    at_second = np.maximum(np.maximum(rss[:, 0], rss[:, 1]), np.maximum(rss[:, 2], rss[:, 3]))
    return at_first, at_second


def scatter_per_antenna(at_first: np.ndarray, at_second: np.ndarray, pairs: KeptPairs,
                        n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kept pairs' RSS on all N nodes, ``-inf`` (no link) on every cut pair.

    Returns ``(rss_per_antenna, pair_rss, best_antenna)`` as
    :class:`channel.measurement.RfMeasurement`: float32 (N, N, 4), float32 (N, N) and
    int (N, N) after diversity (3.20)-(3.21), which is taken on the kept pairs only
    (antenna 0 on a cut pair, as on any all ``-inf`` row).
    """
    per_antenna = np.full((n * n, N_ANTENNAS), -np.inf, np.float32)
    pair = np.full(n * n, -np.inf, np.float32)
    best = np.zeros(n * n, np.intp)
    for rx, tx, values in ((pairs.first, pairs.second, at_first),
                           (pairs.second, pairs.first, at_second)):
        flat = rx * n + tx
        per_antenna[flat] = values
        pair[flat], best[flat] = diversity(values)
    return per_antenna.reshape(n, n, N_ANTENNAS), pair.reshape(n, n), best.reshape(n, n)


def kept_aggregate(at_first: np.ndarray, at_second: np.ndarray, pairs: KeptPairs,
                   positions: np.ndarray, vicinity_m: float | np.ndarray,
                   horizontal: bool) -> tuple[np.ndarray, np.ndarray]:
    """Aggregate RSS per antenna (3.19) over the kept pairs in the vicinity, and the mask.

    Returns ``(aggregate, in_vicinity)``: dBW, float32, (N, 4), ``-inf`` for a node with no
    kept neighbour in its vicinity; and per kept pair ``(j in the vicinity of i, i in that
    of j)``, bool, (2, P).
    """
    n = positions.shape[0]
    axes = 2 if horizontal else 3
    delta = np.broadcast_to(np.asarray(vicinity_m, dtype=float), (n,))
    d = np.linalg.norm(positions[pairs.second, :axes] - positions[pairs.first, :axes], axis=1)
    near = np.stack([d <= delta[pairs.first], d <= delta[pairs.second]])
    lin_first = 10.0 ** (at_first / np.float32(10.0)) * near[0][:, None]
    lin_second = 10.0 ** (at_second / np.float32(10.0)) * near[1][:, None]
    slots = np.arange(N_ANTENNAS)
    index = np.concatenate([(pairs.first[:, None] * N_ANTENNAS + slots).ravel(),
                            (pairs.second[:, None] * N_ANTENNAS + slots).ravel()])
    total = np.bincount(index, np.concatenate([lin_first.ravel(), lin_second.ravel()]),
                        minlength=n * N_ANTENNAS).reshape(n, N_ANTENNAS)
    with np.errstate(divide="ignore"):
        return (10.0 * np.log10(total)).astype(np.float32), near


def above_threshold_bound(distance_m: np.ndarray, directional_i: np.ndarray,
                          directional_j: np.ndarray, rf: RfParams,
                          antenna: AntennaParams) -> np.ndarray:
    """Upper bound of the probability that a node pair is above v at one step, per pair.

    With peak gains at both ends and the antennas as close as the arms allow, the pair
    reaches v only if some antenna pair's chi exceeds the margin m = v - RSS_max(d):
    ``n_i n_j Q(m / sigma)`` (union bound; 1 where m <= 0, 0 without shadowing where m > 0).
    For a cut pair m >= k sigma, so this is at most :func:`cut_link_probability`.
    """
    peak = np.where(directional_i, antenna.peak_gain_dbi, rf.omni_gain_db) + np.where(
        directional_j, antenna.peak_gain_dbi, rf.omni_gain_db)
    arms = antenna.arm_length_m * (directional_i.astype(float) + directional_j)
    closest = np.maximum(distance_m - arms, 0.0)
    margin = rf.rss_threshold_db - (rf.tx_power_dbw + peak - path_loss_db(closest, rf))
    pairs = np.where(directional_i, N_ANTENNAS, 1) * np.where(directional_j, N_ANTENNAS, 1)
    if rf.shadowing_sigma_db <= 0.0:
        return (margin <= 0.0).astype(float)
    return np.minimum(1.0, pairs * ndtr(-margin / rf.shadowing_sigma_db))


def cutoff_is_on(rf: RfParams) -> bool:
    """Whether ``rf.cutoff_sigmas`` asks for the cutoff (``inf``: every pair evaluated)."""
    return math.isfinite(rf.cutoff_sigmas)
