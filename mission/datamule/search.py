"""Source-direction estimate from the quadrotor's four arm antennas, Sec. 4.3.3, (4.43)-(4.47).

Every bus step the mule's radio reports one RSS sample per antenna (``net/rss/<mule>``,
(4.35)-(4.36)) and the optical link one strength sample (``net/optical/<sensor>/<mule>``,
(4.37)); with the bus step of 10 ms that is N = 100 samples per T = 1 s. Each sample
updates the exponentially weighted averages Q_i (4.43) and O (4.47) with the forgetting
factor eta; every T the direction estimate mu (4.44)-(4.46) is formed from Q:

1. Q_RF = [Q_1 .. Q_4] (4.44), min-max normalised (4.45);
2. of the opposite antennas 1 and 3 the larger Q is kept, and of 2 and 4;
3. mu = R (Qbar_13 l_13 + Qbar_24 l_24) (4.46), l the antennas' positions in the body.

The l are in the body's x-y plane (arm tips), so mu is horizontal up to the tilt R
gives it: the mule's altitude changes only through tilt (docs/datamule.md, Part B
decision 2). Pure numpy, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from channel.antenna import body_antenna_layout
from channel.params import load_antenna


def dbw_to_dbm(value_dbw: float) -> float:
    """dBW -> dBm (the channel reports dBW; tau_OW of Sec. 4.3.4 is in dBm)."""
    return value_dbw + 30.0


def antenna_layout(preset: str = "antenna_fig_3_4") -> NDArray[np.float64]:
    """Body-frame positions l_i of the four arm antennas, m, shape (4, 3) (Fig. 3.4(a))."""
    return body_antenna_layout(load_antenna(preset))[0]


def min_max_normalise(q: ArrayLike) -> NDArray[np.float64]:
    """(4.45): (Q - min) / (max - min); all zeros when the four averages are equal."""
    q = np.asarray(q, dtype=float)
    upsilon, nu = float(q.max()), float(q.min())
    if not upsilon > nu:
        return np.zeros_like(q)
    return (q - nu) / (upsilon - nu)


def direction_estimate(q_rf: ArrayLike, rotation: ArrayLike, layout: ArrayLike) -> NDArray[np.float64]:
    """mu of (4.46), world frame, m, shape (3,).

    Parameters
    ----------
    q_rf : array_like
        Average RSS of antennas 1..4, dB (any common unit), shape (4,) (4.44).
    rotation : array_like
        R, body (FLU) to world (ENU), shape (3, 3).
    layout : array_like
        l_i, body-frame antenna positions, m, shape (4, 3); antennas 1-3 and 2-4 opposite.
    """
    q_bar = min_max_normalise(q_rf)
    layout = np.asarray(layout, dtype=float)
    i13 = 0 if q_rf[0] >= q_rf[2] else 2       # step 3: the larger of antennas 1 and 3
    i24 = 1 if q_rf[1] >= q_rf[3] else 3       # step 5: the larger of antennas 2 and 4
    body = q_bar[i13] * layout[i13] + q_bar[i24] * layout[i24]
    return np.asarray(rotation, dtype=float) @ body


@dataclass(frozen=True)
class SearchConfig:
    """Parameters of the estimate (Sec. 4.3.4 values).

    Attributes
    ----------
    eta : float
        Forgetting factor of (4.43) and (4.47), in (0, 1].
    samples_per_period : int
        N, samples per period T (one per bus step).
    optical_floor_dbm : float
        Strength averaged into O for a sample without light (the channel's -inf outside the
        detector's FOV, (4.3)), dBm.
    tau_ow_dbm : float
        tau_OW, dBm: hover once O exceeds it.
    """

    eta: float = 0.9
    samples_per_period: int = 100
    optical_floor_dbm: float = -100.0
    tau_ow_dbm: float = -25.0


class DirectionSearch:
    """The averages Q_i and O and the estimate mu (module docstring).

    A sample with no RSS at all (the sensor not on the air yet) is skipped; the first
    finite sample initialises the averages (the text gives no initial value).
    """

    def __init__(self, config: SearchConfig, layout: ArrayLike) -> None:
        self.config = config
        self.layout = np.asarray(layout, dtype=float)
        self.q: NDArray[np.float64] | None = None
        self.o: float | None = None
        self.samples = 0
        self.mu = np.zeros(3)
        self.updates = 0

    def add_rf(self, rss_per_antenna: ArrayLike) -> None:
        """(4.43) for one sample of the four antennas, dB, shape (4,)."""
        p = np.asarray(rss_per_antenna, dtype=float)
        if not np.all(np.isfinite(p)):
            return
        eta = self.config.eta
        self.q = p.copy() if self.q is None else eta * self.q + (1.0 - eta) * p

    def add_optical(self, strength_dbm: float) -> None:
        """(4.47) for one sample of the optical strength, dBm (-inf: no light)."""
        s = strength_dbm if math.isfinite(strength_dbm) else self.config.optical_floor_dbm
        s = max(s, self.config.optical_floor_dbm)
        eta = self.config.eta
        self.o = s if self.o is None else eta * self.o + (1.0 - eta) * s

    def tick(self, rotation: ArrayLike) -> bool:
        """Count one sample period; every N samples recompute mu. True when mu was updated."""
        self.samples += 1
        if self.samples % self.config.samples_per_period or self.q is None:
            return False
        self.mu = direction_estimate(self.q, rotation, self.layout)
        self.updates += 1
        return True

    @property
    def optical_above_threshold(self) -> bool:
        """O > tau_OW (Sec. 4.3.3: below or at the threshold the mule searches)."""
        return self.o is not None and self.o > self.config.tau_ow_dbm

    def desired_direction(self) -> NDArray[np.float64]:
        """v of Sec. 4.3.3: mu while O <= tau_OW, the zero vector (hover) above it."""
        return np.zeros(3) if self.optical_above_threshold else self.mu.copy()
