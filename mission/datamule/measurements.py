"""The transmitter's sensing of the receiver, (4.14)-(4.17), generated from the bodies' truth.

The mission owns this sensor: the true turn rate, horizontal range and bearing come from
the receiver's and the transmitter's ground truth (``state/<name>``), the noise from the
mission participant's own generator (``context.rng("measurements")``), so a seed fixes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bridge.geometry import wrap_pi
from bridge.schemas.state import BodyState


@dataclass(frozen=True)
class Sigmas:
    """Measurement noise, Table 4.2 (sigma_r = sigma_b = sigma_omega = sqrt(0.5)).

    Attributes
    ----------
    r : float
        sigma_r, m.
    b : float
        sigma_b, rad (decision M1: read as rad).
    omega : float
        sigma_omega, rad/s.
    """

    r: float = math.sqrt(0.5)
    b: float = math.sqrt(0.5)
    omega: float = math.sqrt(0.5)


@dataclass(frozen=True)
class Measurement:
    """One sample of (4.14)-(4.16), with the noiseless values beside it.

    Attributes
    ----------
    t_us : int
        When the poses were true, us.
    z_omega, z_r, z_b : float
        Turn rate (rad/s), horizontal range (m) and bearing (rad, wrapped) measured.
    omega, r, b : float
        The same without noise.
    """

    t_us: int
    z_omega: float
    z_r: float
    z_b: float
    omega: float
    r: float
    b: float


def measure(rx: BodyState, tx: BodyState, sigmas: Sigmas, rng: np.random.Generator) -> Measurement:
    """z_omega (4.14), z_r (4.15) and z_b (4.16) of the receiver seen from the transmitter.

    The three draws are made in that order from ``rng`` (one standard normal each).
    """
    dx = float(rx.position[0] - tx.position[0])
    dy = float(rx.position[1] - tx.position[1])
    omega = float(rx.angular_rate[2])
    r, b = math.hypot(dx, dy), math.atan2(dy, dx)
    n = rng.standard_normal(3)
    return Measurement(int(rx.t_us), omega + sigmas.omega * float(n[0]), r + sigmas.r * float(n[1]),
                       wrap_pi(b + sigmas.b * float(n[2])), omega, r, b)
