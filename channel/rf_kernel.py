"""The per-step RF kernel on distinct antennas: the fast path of :func:`measure_rf`.

:func:`channel.rf.antenna_pair_rss` works on the padded (N, 4, N, 4) tensor, where an
omnidirectional node repeats one antenna four times (same phase centre, no boresight,
one shared shadowing draw, :mod:`channel.shadowing`). Here every distinct antenna is
evaluated once, (M, M) with M = 4 N_directional + N_omni, and the padded per-antenna
RSS of (3.16)-(3.21) is rebuilt by indexing. Every element goes through the same
floating-point operations in the same order as in ``antenna_pair_rss`` (same centring,
same Gram form, same float32 stages), so the result is bit-identical to the padded path
(checked in ``tests/test_channel_rf_kernel.py``); for a team of half rovers it is ~2.5x
less arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from channel.antenna import N_ANTENNAS, AntennaGeometry
from channel.params import AntennaParams, RfParams
from channel.rf import pair_terms, reference_path_loss_db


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


def _gain_db(cos: np.ndarray, params: AntennaParams) -> np.ndarray:
    """:func:`channel.antenna.directional_gain_db` in place on a temporary ``cos``."""
    np.maximum(cos, -1.0, out=cos)
    np.minimum(cos, 1.0, out=cos)
    np.arccos(cos, out=cos)
    cos *= np.sqrt(12.0) / np.deg2rad(params.main_lobe_deg)
    cos *= cos
    np.minimum(cos, params.max_attenuation_db, out=cos)
    cos *= -1.0
    if params.normalisation != "peak":
        cos += params.peak_gain_dbi
    return cos


def distinct_pair_rss(geometry: AntennaGeometry, index: AntennaIndex, rf: RfParams,
                      antenna: AntennaParams, chi_db: np.ndarray | None = None) -> np.ndarray:
    """RSS of every distinct receive antenna from every distinct transmit antenna, dBW.

    Equals ``antenna_pair_rss(geometry, rf, antenna, chi)`` at the slots ``index.rep``
    bit for bit, (4.35)-(4.36) with the pattern of Fig. 3.4; same-node pairs ``-inf``.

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
    dist2, inv, bp, self_term = pair_terms(pos, bore, rf)
    weight = geometry.directional[index.node].astype(np.float32)
    gain = np.subtract(bp, self_term[:, None])
    gain *= inv
    _gain_db(gain, antenna)
    gain *= weight[:, None]
    g_tx = np.subtract(bp.T, self_term[None, :], order="C")  # C order: inv is C
    g_tx *= inv
    _gain_db(g_tx, antenna)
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
