"""The channel service's pure per-step core: every link of every radio at once.

One vectorised call per step for all nodes (no per-pair Python): RF measurement of the
bodies on the air (:func:`channel.measurement.measure_rf`), the optical budget of every
pair of optical transceivers, and the per-link payload rates the traffic engine uses.
Bodies whose state has not arrived yet are off the air: ``-inf`` RSS, no links.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from channel.antenna import RadioBatch
from channel.cone import cone_coordinates, connectivity_cone, in_cone
from channel.measurement import RfMeasurement, measure_rf
from channel.network import Connectivity, connectivity
from channel.optical import packet_error_rate, snr
from channel.pointing import fixed_axis, gimbal_axis, optical_links
from channel.service_config import ServiceConfig
from channel.shadowing import spatial_correlation, temporal_correlation


@dataclass(frozen=True)
class Poses:
    """Where every radio node is at one step.

    Attributes
    ----------
    positions : m, world ENU, shape (N, 3).
    rotations : body FLU -> world ENU, shape (N, 3, 3).
    kinds : radio kind per node, ``"quad4"`` or ``"omni"``.
    aerial : node is a quadrotor (fixed optical transceivers look down), bool, (N,).
    active : a state has arrived for the node, bool, (N,).
    """

    positions: np.ndarray
    rotations: np.ndarray
    kinds: tuple[str, ...]
    aerial: np.ndarray
    active: np.ndarray


@dataclass(frozen=True)
class RfStep:
    """RF measurement of all N nodes (inactive rows/columns ``-inf``), see RfMeasurement."""

    rss_per_antenna: np.ndarray
    pair_rss: np.ndarray
    best_antenna: np.ndarray
    aggregate_per_antenna: np.ndarray
    aggregate: np.ndarray
    graph: Connectivity


def shadowing_rho(config: ServiceConfig, dt_s: float, moved_m: np.ndarray) -> float | np.ndarray:
    """Step-to-step shadowing correlation for the configured mode (3.18)."""
    if config.shadowing == "frozen":
        return 1.0
    if config.shadowing == "temporal":
        return temporal_correlation(dt_s, config.shadowing_tau_s)
    if config.shadowing == "spatial":
        return spatial_correlation(moved_m, config.shadowing_decorrelation_m)
    return 0.0


def rf_step(poses: Poses, config: ServiceConfig, rng: np.random.Generator,
            previous_chi: np.ndarray | None, rho: float | np.ndarray) -> tuple[RfStep, np.ndarray | None]:
    """RF measurement of the active nodes, scattered into all-N arrays; also the new chi.

    ``previous_chi`` must belong to the same active set (the caller resets it to None
    when a node joins); inactive nodes get ``-inf`` RSS and no edge.
    """
    n = len(poses.kinds)
    act = np.flatnonzero(poses.active)
    if act.size == 0:
        empty = np.full((n, n, 4), -np.inf, np.float32)
        return RfStep(empty, empty[..., 0], np.zeros((n, n), np.int64), np.full((n, 4), -np.inf),
                      np.full(n, -np.inf), connectivity(empty[..., 0], config.rf.rss_threshold_db)), None
    full = act.size == n
    radios = RadioBatch(poses.positions[act], poses.rotations[act],
                        tuple(poses.kinds[i] for i in act))
    vicinity = None if config.vicinity_m is None else config.vicinity_m[act]
    meas: RfMeasurement = measure_rf(radios, config.rf, config.antenna, rng, previous_chi, rho,
                                     vicinity)
    if full:
        return RfStep(meas.rss_per_antenna, meas.pair_rss, meas.best_antenna,
                      meas.aggregate_per_antenna, meas.aggregate, meas.graph), meas.shadowing_db
    grid = np.ix_(act, act)
    per_antenna = np.full((n, n, 4), -np.inf, np.float32)
    per_antenna[grid] = meas.rss_per_antenna
    pair = np.full((n, n), -np.inf, np.float32)
    pair[grid] = meas.pair_rss
    best = np.zeros((n, n), np.int64)
    best[grid] = meas.best_antenna
    agg_k = np.full((n, 4), -np.inf)
    agg_k[act] = meas.aggregate_per_antenna
    agg = np.full(n, -np.inf)
    agg[act] = meas.aggregate
    allowed = None
    if meas.link_allowed is not None:
        allowed = np.zeros((n, n), bool)
        allowed[grid] = meas.link_allowed
    graph = connectivity(pair, config.rf.rss_threshold_db, allowed)
    return RfStep(per_antenna, pair, best, agg_k, agg, graph), meas.shadowing_db


@dataclass(frozen=True)
class OpticalStep:
    """Optical budget of every ordered pair of optical nodes, ``[tx, rx]``, shape (M, M).

    Attributes
    ----------
    nodes : indices of the optical nodes into the radio order, shape (M,).
    distance, phi, psi, power_w, strength_db, bit_rate : see
        :class:`channel.pointing.OpticalLinks`.
    snr_db : SNR at B_min, dB, (4.8).
    in_cone : Tx inside Rx's connectivity cone for (B_min, phi_max), Alg. 4.3.
    link : the pair carries payloads (both active, rate (4.9) >= B_min), bool.
    rate_bps : payload rate min(B, B_max) where ``link``, else 0, bit/s.
    """

    nodes: np.ndarray
    distance: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    power_w: np.ndarray
    strength_db: np.ndarray
    snr_db: np.ndarray
    bit_rate: np.ndarray
    in_cone: np.ndarray
    link: np.ndarray
    rate_bps: np.ndarray


def optical_axes(poses: Poses, nodes: np.ndarray, modes: list[str],
                 gimbal: np.ndarray, gimbal_body: np.ndarray) -> np.ndarray:
    """Transceiver axes of the optical nodes, unit vectors, world ENU, shape (M, 3).

    ``gimbal`` holds (pan, tilt) per optical node, rad, shape (M, 2), used where the mode
    is ``"gimbal"``; ``gimbal_body`` says those angles are body-frame, bool (M,).
    """
    rot = poses.rotations[nodes]
    world = gimbal_axis(gimbal[:, 0], gimbal[:, 1])
    body = gimbal_axis(gimbal[:, 0], gimbal[:, 1], rot)
    pointed = np.where(gimbal_body[:, None], body, world)
    down, up = fixed_axis(rot, "down"), fixed_axis(rot, "up")
    looks_down = np.array([m == "down" or (m == "auto" and poses.aerial[i])
                           for m, i in zip(modes, nodes)], bool)
    fixed = np.where(looks_down[:, None], down, up)
    is_gimbal = np.array([m == "gimbal" for m in modes], bool)
    return np.where(is_gimbal[:, None], pointed, fixed)


def optical_step(poses: Poses, config: ServiceConfig, nodes: np.ndarray,
                 axes: np.ndarray, rng: np.random.Generator | None = None) -> OpticalStep:
    """Optical budget (4.1)-(4.9), (4.37), SNR (4.8) and cone test of all optical pairs.

    With ``strength_noise_sigma_db`` > 0, zeta of (4.37) is drawn from ``rng`` for every
    ordered pair; with 0 nothing is drawn.
    """
    oc = config.optical
    p = poses.positions[nodes]
    zeta_db = 0.0
    if oc.strength_noise_sigma_db > 0.0:
        zeta_db = rng.normal(0.0, oc.strength_noise_sigma_db, (len(nodes), len(nodes)))
    links = optical_links(p, axes, oc.params, zeta_db=zeta_db)
    with np.errstate(divide="ignore"):
        snr_db = 10.0 * np.log10(snr(links.power_w, oc.min_bit_rate_bps, oc.params))
    cone = connectivity_cone(oc.params, oc.min_bit_rate_bps, np.deg2rad(oc.max_pointing_error_deg))
    h, r = cone_coordinates(p[:, None, :], p[None, :, :])
    inside = in_cone(cone, h, r)
    active = poses.active[nodes]
    link = (links.bit_rate >= oc.min_bit_rate_bps) & active[:, None] & active[None, :]
    np.fill_diagonal(link, False)
    rate = np.where(link, np.minimum(links.bit_rate, oc.max_bit_rate_bps), 0.0)
    return OpticalStep(nodes, links.distance, links.phi, links.psi, links.power_w,
                       links.strength_db, snr_db, links.bit_rate, inside, link, rate)


def link_rates(config: ServiceConfig, graph: Connectivity,
               optical: OpticalStep | None) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per-medium goodput ``[tx, rx]``, bytes/s, (N, N), and loss of unreliable payloads.

    RF: ``rf_rate_bps`` on every edge of (3.22). Optical: the (4.9) rate, capped, where it
    reaches B_min; unreliable payloads are lost with the packet error rate at the target BER.
    """
    n = len(config.nodes)
    rf = graph.matrix.astype(float) * (config.rf_rate_bps / 8.0)
    rates = {"rf": rf, "optical": np.zeros((n, n))}
    loss = {"rf": np.full((n, n), config.rf_loss_probability), "optical": np.zeros((n, n))}
    if optical is not None:
        grid = np.ix_(optical.nodes, optical.nodes)
        rates["optical"][grid] = optical.rate_bps / 8.0
        per = float(packet_error_rate(config.optical.params.ber, config.optical.mtu_bytes))
        loss["optical"][grid] = np.where(optical.link, per, 0.0)
    return rates, loss
