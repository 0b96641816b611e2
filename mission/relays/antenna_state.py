"""The antenna-diversity state of a relay, (3.27)-(3.28), and the reward (3.29).

The relay's radio reports, per neighbour, the RSS at each of its four arm antennas (the
channel service's ``net/rss/<relay>`` table). (3.27) sums, per antenna, the linear
powers of the *sensors in the relay's vicinity* only; (3.28) takes the best antenna: its
RSS is RSS_rj and its number is the learner's state x_j = A_rj.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bridge.schemas.net import RssReport

N_ANTENNAS = 4
REWARD_CONNECTED = 100.0


def sensor_rss(report: RssReport | None, sensors: Sequence[str]) -> NDArray[np.float64]:
    """RSS_rj^k per sensor (rows, in ``sensors``' order) and antenna k (columns), dBW, from
    the relay radio's newest table (``net/rss/<relay>``); -inf where a sensor is not in it
    or no table came yet."""
    rss = np.full((len(sensors), N_ANTENNAS), -np.inf)
    if report is not None:
        for i, sensor in enumerate(sensors):
            if sensor in report.neighbours:
                rss[i] = report.rss_per_antenna[report.neighbours.index(sensor)]
    return rss


def sensor_aggregate(rss_per_antenna_db: ArrayLike, in_vicinity: ArrayLike) -> NDArray[np.float64]:
    """RSS_rj^(k) of (3.27), dBW, shape (4,): linear sum over the sensors in the vicinity.

    Parameters
    ----------
    rss_per_antenna_db : RSS of each sensor at each receive antenna, dBW, shape (K, 4).
    in_vicinity : sensor i is in N_rj (3.15), bool, shape (K,).

    No sensor in the vicinity gives ``-inf`` on every antenna.
    """
    rss = np.asarray(rss_per_antenna_db, dtype=float).reshape(-1, N_ANTENNAS)
    mask = np.asarray(in_vicinity, dtype=bool).reshape(-1)
    linear = np.where(mask[:, None], 10.0 ** (rss / 10.0), 0.0).sum(axis=0)
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(linear)


def antenna_state(aggregate_db: ArrayLike) -> tuple[float, int]:
    """[RSS_rj, A_rj] of (3.28): the best aggregate and its antenna, 0-based (A_rj - 1).

    Ties (all ``-inf`` when no sensor is near) give the lowest antenna number.
    """
    agg = np.asarray(aggregate_db, dtype=float)
    k = int(np.argmax(agg))
    return float(agg[k]), k


def reward(rss_db: float, threshold_db: float) -> float:
    """rho_j of (3.29): 100 if RSS_rj > v, else 0."""
    return REWARD_CONNECTED if rss_db > threshold_db else 0.0
