"""RF received signal strength: log-distance path loss with a Friis reference.

Equations (3.15)-(3.21), (3.27)-(3.28) and (4.35)-(4.36). All powers in dBW (the
dissertation's "dB": p_TX = 60 mW = -12.22 dB). Pair tensors are indexed
``[i, k, j, l]`` = receiver node i, its antenna k, transmitter node j, its antenna l.
"""

from __future__ import annotations

import numpy as np

from channel.antenna import AntennaGeometry, directional_gain_db
from channel.params import AntennaParams, RfParams


def reference_path_loss_db(params: RfParams, g_tx_db: np.ndarray | float = 0.0,
                           g_rx_db: np.ndarray | float = 0.0) -> np.ndarray:
    """Friis reference loss P_o at d_o, dB, (4.36); equals -10 log10(kappa) of (3.17)."""
    free = 20.0 * np.log10(4.0 * np.pi * params.reference_distance_m / params.wavelength_m)
    return free - np.asarray(g_tx_db) - np.asarray(g_rx_db)


def path_loss_db(distance_m: np.ndarray, params: RfParams) -> np.ndarray:
    """Isotropic path loss, dB: free space up to d_o, slope 10 alpha dB/decade beyond.

    The two-segment log-distance model of Section 3.2.1 / (3.16), (4.35). Distances are
    clamped to lambda / (4 pi), where free-space loss reaches 0 dB, so that the received
    power never exceeds the transmitted power.
    """
    d_o = params.reference_distance_m
    lam = params.wavelength_m
    log_d = np.log10(np.maximum(np.asarray(distance_m, dtype=float), lam / (4.0 * np.pi)))
    ref = 20.0 * np.log10(4.0 * np.pi * d_o / lam)
    slope = np.where(log_d <= np.log10(d_o), 20.0, 10.0 * params.path_loss_exponent)
    return ref + slope * (log_d - np.log10(d_o))


def rss_db(distance_m: np.ndarray, params: RfParams, g_tx_db: np.ndarray | float = 0.0,
           g_rx_db: np.ndarray | float = 0.0, chi_db: np.ndarray | float = 0.0) -> np.ndarray:
    """Received signal strength of one antenna pair, dBW, (4.35) with (4.36) / (3.20).

    ``P_Tx + G_Tx + G_Rx - PL(d) + chi``; chi is the log-normal shadowing of (3.18) in dB.
    """
    return (params.tx_power_dbw + np.asarray(g_tx_db) + np.asarray(g_rx_db)
            - path_loss_db(distance_m, params) + np.asarray(chi_db))


def antenna_pair_rss(geometry: AntennaGeometry, rf: RfParams, antenna: AntennaParams,
                     chi_db: np.ndarray | None = None) -> np.ndarray:
    """RSS of every receive antenna from every transmit antenna, dBW, shape (N, 4, N, 4).

    The reference form of the model, in float64: distances antenna to antenna, each
    antenna's gain toward the other end from its boresight (Section 3.2.2) by
    :func:`channel.antenna.directional_gain_db`, and (4.35)-(4.36) by :func:`rss_db`.
    The per-step path of :func:`channel.measurement.measure_rf` (:mod:`channel.rf_kernel`,
    float32 on distinct antennas) is tested against it to 1e-3 dB. Self pairs (i == j) are
    ``-inf``.

    Parameters
    ----------
    geometry : world-frame antenna placement, from :func:`channel.antenna.antenna_geometry`.
    rf, antenna : link and pattern parameters.
    chi_db : shadowing, dB, shape (N, 4, N, 4), symmetric under (i, k) <-> (j, l);
        ``None`` for the noise-free mean.
    """
    n, k = geometry.positions.shape[:2]
    m = n * k
    pos = geometry.positions.reshape(m, 3)
    bore = geometry.boresights.reshape(m, 3)
    offset = pos[None, :, :] - pos[:, None, :]  # [a, b]: from antenna a to antenna b, m
    distance = np.sqrt(np.einsum("abc,abc->ab", offset, offset))
    toward = offset / np.maximum(distance, np.finfo(float).tiny)[..., None]
    directional = np.repeat(geometry.directional, k)
    g_rx = np.where(directional[:, None],
                    directional_gain_db(np.einsum("ac,abc->ab", bore, toward), antenna),
                    rf.omni_gain_db)
    g_tx = np.where(directional[None, :],
                    directional_gain_db(-np.einsum("bc,abc->ab", bore, toward), antenna),
                    rf.omni_gain_db)
    chi = 0.0 if chi_db is None else np.asarray(chi_db, dtype=float).reshape(m, m)
    rss = rss_db(distance, rf, g_tx, g_rx, chi).reshape(n, k, n, k)
    rss[np.arange(n), :, np.arange(n), :] = -np.inf
    return rss


def rss_matrix(geometry: AntennaGeometry, rf: RfParams, antenna: AntennaParams,
               chi_db: np.ndarray | None = None) -> np.ndarray:
    """RSS per receive antenna, dBW, shape (N, N, 4): ``[i, j, k]`` = Rx i, Tx j, antenna k.

    A four-antenna transmitter sends on its best antenna for the pair (transmit
    selection, the reciprocal of (3.21)); omnidirectional receivers repeat one value over k.
    """
    rss = antenna_pair_rss(geometry, rf, antenna, chi_db)
    # elementwise maxima of the four slices beat a reduction over a length-4 axis
    best = np.maximum(np.maximum(rss[..., 0], rss[..., 1]), np.maximum(rss[..., 2], rss[..., 3]))
    return np.moveaxis(best, 1, 2)


def diversity(rss_per_antenna: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Selection diversity, (3.21) and (3.28): best RSS and its antenna index.

    Parameters
    ----------
    rss_per_antenna : dB, shape (..., 4).

    Returns
    -------
    rss : dB, shape (...): the maximum over antennas.
    antenna : 0-based index of that antenna (the dissertation's A_{r_j} minus one), the
        first one on a tie, as ``argmax``.
    """
    # elementwise over the antenna slices: much faster than a reduction over a short last axis
    slices = [rss_per_antenna[..., k] for k in range(rss_per_antenna.shape[-1])]
    best = slices[0]
    for values in slices[1:]:
        best = np.maximum(best, values)
    index = np.zeros(best.shape, np.intp)
    for k in range(len(slices) - 1, 0, -1):  # the last assignment wins: the first maximum
        index[slices[k] == best] = k
    index[slices[0] == best] = 0
    return best, index


def pair_rss(rss_per_antenna: np.ndarray) -> np.ndarray:
    """Per-neighbour RSS_{n_i, n_j}, dBW, shape (N, N), (3.20) after diversity (3.21)."""
    return rss_per_antenna.max(axis=-1)


def neighbours(positions: np.ndarray, vicinity_m: float | np.ndarray,
               horizontal: bool = False) -> np.ndarray:
    """Vicinity sets (3.15) as a mask, bool, shape (N, N), no self-loops.

    Parameters
    ----------
    positions : m, world ENU, shape (N, 3).
    vicinity_m : delta_{n_i}, m, scalar or shape (N,) (row i uses delta of node i).
    horizontal : distance in the x-y plane (the vicinity circles of Figs. 3.5-3.7).
    """
    n = positions.shape[0]
    if np.all(np.asarray(vicinity_m, dtype=float) == np.inf):
        return ~np.eye(n, dtype=bool)  # unbounded: every finite distance is in the vicinity
    axes = 2 if horizontal else 3
    diff = positions[None, :, :axes] - positions[:, None, :axes]
    dist = np.sqrt(np.einsum("ijc,ijc->ij", diff, diff))
    mask = dist <= np.asarray(vicinity_m, dtype=float).reshape(-1, 1)
    np.fill_diagonal(mask, False)
    return mask


def aggregate_rss(rss_per_antenna: np.ndarray, neighbour_mask: np.ndarray) -> np.ndarray:
    """Aggregate RSS of each node per antenna, dBW, shape (N, 4), (3.19) / (3.27).

    Powers P_ij of the neighbours in ``neighbour_mask`` (N, N) are summed linearly;
    a node with no neighbour gets ``-inf``. Apply :func:`diversity` for (3.21) / (3.28).
    """
    lin = 10.0 ** (rss_per_antenna / 10.0)
    if not np.array_equal(neighbour_mask, ~np.eye(neighbour_mask.shape[0], dtype=bool)):
        lin = np.where(neighbour_mask[:, :, None], lin, 0.0)
    else:  # every other node is a neighbour: only the self pair is zeroed, as the mask would
        lin[np.arange(lin.shape[0]), np.arange(lin.shape[0])] = 0.0
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(lin.sum(axis=1))
