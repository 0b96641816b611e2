"""The per-step RF kernel on distinct antennas: the fast path behind :func:`measure_rf`.

The model is :func:`channel.rf.antenna_pair_rss` on the padded (N, 4, N, 4) tensor, where
an omnidirectional node repeats one antenna four times (same phase centre, no boresight,
one shared shadowing draw, :mod:`channel.shadowing`), with the pattern of
:func:`channel.antenna.directional_gain_db`. Here every distinct antenna is evaluated
once, (M, M) with M = 4 N_directional + N_omni (~2.5x less arithmetic for a team of half
rovers), distances by the Gram form of centred positions, the pair terms in float32
(1e-6 dB resolution, half the memory traffic), buffers reused in place; the padded
per-antenna RSS of (3.16)-(3.21) is rebuilt by indexing. It agrees with the reference to
1e-3 dB (``tests/test_channel_rf_kernel.py``); it is what every run computes, so outputs
are deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from channel.antenna import N_ANTENNAS, AntennaGeometry, directional_gain_db
from channel.params import AntennaParams, RfParams
from channel.rf import reference_path_loss_db


@dataclass(frozen=True)
class AntennaIndex:
    """Map between padded antenna slots and distinct antennas.

    Attributes
    ----------
    slot : distinct antenna of each padded slot ``i * 4 + k``, shape (4 N,).
    rep : one padded slot standing for each distinct antenna, shape (M,).
    node : node of each distinct antenna, shape (M,).
    start : first distinct antenna of each node (for ``reduceat``), shape (N,).
    """

    slot: np.ndarray
    rep: np.ndarray
    node: np.ndarray
    start: np.ndarray

    @property
    def size(self) -> int:
        """Number M of distinct antennas."""
        return int(self.rep.shape[0])

    @classmethod
    def of(cls, directional: np.ndarray) -> AntennaIndex:
        """Index of a batch: four antennas per directional node, one per omni node."""
        directional = np.asarray(directional, dtype=bool)
        n = directional.shape[0]
        per_node = np.where(directional, N_ANTENNAS, 1)
        start = np.concatenate([[0], np.cumsum(per_node)[:-1]]).astype(np.intp)
        k = np.arange(N_ANTENNAS)[None, :] * directional[:, None]
        slot = (start[:, None] + k).ravel()
        node = np.repeat(np.arange(n), per_node)
        rep = node * N_ANTENNAS + (np.arange(node.shape[0]) - start[node])
        return cls(slot, rep.astype(np.intp), node.astype(np.intp), start)

    def pair_values(self, per_node_pair: np.ndarray) -> np.ndarray:
        """A per-node-pair quantity, shape (N, N) or broadcastable, on (M, M) antenna pairs."""
        values = np.asarray(per_node_pair)
        if values.ndim == 0:
            return values
        n = self.start.shape[0]
        return values.reshape(n, n)[np.ix_(self.node, self.node)]


def _pair_terms(pos: np.ndarray, bore: np.ndarray, rf: RfParams):
    """Shared geometry of every antenna pair (a, b), positions centred, shape (M, 3).

    Returns ``(dist2, inv, bp, self_term)``: squared distance floored at the near-field
    limit and 1/distance, float32 (M, M); ``bore_a . pos_b`` and ``bore_a . pos_a``, from
    which the cosine off boresight on either side follows.
    """
    # Gram form of |p_a - p_b|^2 (positions centred, so cancellation stays ~1e-14 m^2)
    sq = np.einsum("ac,ac->a", pos, pos)
    dist2 = pos @ pos.T
    dist2 *= -2.0
    dist2 += sq[:, None]
    dist2 += sq[None, :]
    d_floor = rf.wavelength_m / (4.0 * np.pi)
    np.maximum(dist2, d_floor * d_floor, out=dist2)
    # float32 from here on: 1e-6 dB resolution, half the memory traffic
    dist2 = dist2.astype(np.float32)
    inv = np.sqrt(dist2)
    np.reciprocal(inv, out=inv)
    bp = (bore @ pos.T).astype(np.float32)
    self_term = np.einsum("ac,ac->a", bore, pos).astype(np.float32)
    return dist2, inv, bp, self_term


def distinct_pair_rss(geometry: AntennaGeometry, index: AntennaIndex, rf: RfParams,
                      antenna: AntennaParams, chi_db: np.ndarray | None = None) -> np.ndarray:
    """RSS of every distinct receive antenna from every distinct transmit antenna, dBW.

    ``antenna_pair_rss(geometry, rf, antenna, chi)`` at the slots ``index.rep`` to
    1e-3 dB, (4.35)-(4.36) with the pattern of Fig. 3.4; same-node pairs ``-inf``.

    Parameters
    ----------
    geometry : world-frame antenna placement (padded, N x 4).
    index : ``AntennaIndex.of(geometry.directional)``.
    rf, antenna : link and pattern parameters.
    chi_db : shadowing on distinct antennas, dB, float32, shape (M, M), symmetric.

    Returns
    -------
    rss : dBW, float32, shape (M, M), ``[rx antenna, tx antenna]``.
    """
    n, k = geometry.positions.shape[:2]
    padded = geometry.positions.reshape(n * k, 3)
    centre = padded.mean(axis=0) if n * k else np.zeros(3)
    pos = padded[index.rep] - centre
    bore = geometry.boresights.reshape(n * k, 3)[index.rep]
    dist2, inv, bp, self_term = _pair_terms(pos, bore, rf)
    weight = geometry.directional[index.node].astype(np.float32)
    gain = np.subtract(bp, self_term[:, None])
    gain *= inv
    directional_gain_db(gain, antenna, out=gain)
    gain *= weight[:, None]
    g_tx = np.subtract(bp.T, self_term[None, :], order="C")  # C order: inv is C
    g_tx *= inv
    directional_gain_db(g_tx, antenna, out=g_tx)
    g_tx *= weight[None, :]
    gain += g_tx
    omni = np.float32(rf.omni_gain_db) * (np.float32(1.0) - weight)
    gain += omni[:, None]
    gain += omni[None, :]
    # log-distance path loss with free space below d_o, (3.16)-(3.17) / (4.35)-(4.36)
    log_ratio = np.log10(dist2, out=dist2)
    log_ratio *= 0.5
    log_ratio -= np.log10(rf.reference_distance_m)
    near = np.minimum(log_ratio, 0.0, out=inv)
    near *= 20.0 - 10.0 * rf.path_loss_exponent
    log_ratio *= 10.0 * rf.path_loss_exponent
    log_ratio += near
    gain -= log_ratio
    gain += rf.tx_power_dbw - float(reference_path_loss_db(rf))
    if chi_db is not None:
        gain += chi_db
    same = index.node[:, None] == index.node[None, :]
    gain[same] = -np.inf
    return gain


def rss_per_antenna(distinct_rss: np.ndarray, index: AntennaIndex) -> np.ndarray:
    """Per receive antenna RSS, dBW, shape (N, N, 4), as :func:`channel.rf.rss_matrix`.

    Transmit selection is a max over each transmitter's distinct antennas (``reduceat``,
    exact); omnidirectional receivers repeat their one row over k.
    """
    n = index.start.shape[0]
    if n == 0:
        return np.zeros((0, 0, N_ANTENNAS), np.float32)
    best_tx = np.maximum.reduceat(distinct_rss, index.start, axis=1)
    return np.moveaxis(best_tx[index.slot].reshape(n, N_ANTENNAS, n), 1, 2)
