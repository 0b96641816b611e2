"""Point-mass ground receiver of Sec. 4.2.1: constant speed, turn-rate input, (4.12).

    x_{t+1} = x_t + tau [v cos theta_t, v sin theta_t, omega_t]^T

The dissertation gives v = 12 m/s (Sec. 4.2.5) but not omega(t); :class:`TurnProfile` is
the profile we chose (docs/datamule.md, decision R1): a sinusoid
omega(t) = A sin(2 pi t / T), a smooth left-then-right weave. Pure functions, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class TurnProfile:
    """Turn-rate input omega(t) = amplitude sin(2 pi t / period + phase), rad/s.

    Attributes
    ----------
    amplitude_rad_s : float
        A, rad/s.
    period_s : float
        T, s.
    phase_rad : float
        Phase at t = 0, rad.
    """

    amplitude_rad_s: float = 0.4
    period_s: float = 8.0
    phase_rad: float = 0.0

    def omega(self, t_s: float) -> float:
        """omega(t), rad/s."""
        return self.amplitude_rad_s * math.sin(2.0 * math.pi * t_s / self.period_s + self.phase_rad)


def step(x: NDArray[np.float64], omega: float, speed: float, dt: float) -> NDArray[np.float64]:
    """(4.12): the state [x, y, theta] (m, m, rad, ENU) one step of ``dt`` s later."""
    return x + dt * np.array([speed * math.cos(x[2]), speed * math.sin(x[2]), omega])
