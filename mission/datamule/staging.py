"""Placing the transmitter before a tracking run starts: the sweep of Fig. 4.11 per seed.

A trial of ``skyground trials optical-tracking-sweep --seeds 1-12`` must start the
transmitter at the seed's initial distance, but a vehicle's start is a scenario
parameter, the same for every seed. So the quadrotor starts on a pad, the mission flies
it to the seed's start (:func:`sweep_start`) along a minimum-jerk path, holds it there
until it is still, and only then starts the receiver (``mission/<name>/start``) and the
experiment (:class:`Staging`). The receiver waits at its start pose until then.

The starts (decision R2 of docs/datamule.md): trial seed s has d_o = k d_C / 4 with
k = (s - 1) mod 12 + 1 (seeds 1-12 are the 12 distances, 13-24 another draw of them, ...);
azimuth uniform in [0, 2 pi), elevation above the receiver uniform in [10, 40] deg (below
the 45 deg half-angle, so never inside the initial cone), from the mission's generator
``context.rng("start")``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.kit.minimum_jerk import minimum_jerk

DISTANCES = 12


def sweep_start(seed: int, rx_start: NDArray[np.float64], slant_height_m: float,
                rng: np.random.Generator) -> tuple[int, float, NDArray[np.float64]]:
    """(k, d_o, start position) of trial ``seed`` (module docstring), m, ENU."""
    k = (seed - 1) % DISTANCES + 1
    d = k * slant_height_m / 4.0
    azimuth = rng.uniform(0.0, 2.0 * math.pi)
    elevation = math.radians(rng.uniform(10.0, 40.0))
    offset = d * np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                           math.sin(elevation)])
    return k, d, np.array([rx_start[0], rx_start[1], 0.0]) + offset


@dataclass(frozen=True)
class StagingConfig:
    """How the transmitter is flown to its start.

    Attributes
    ----------
    speed_m_s : float
        Mean speed of the minimum-jerk path, m/s (its duration is distance / speed, >= 3 s).
    k_p, k_v, k_i : float
        Tracking gains of the path, 1/s^2, 1/s and 1/s^3 (the integral takes out the
        thrust-map error of the lab profile, a few centimetres of height otherwise).
    integral_limit : float
        Clamp of each component of k_i times the integral, m/s^2.
    hold_s : float
        Time on the start after the path's end, s; then ...
    tolerance_m, still_m_s : float
        ... done at the first step within this distance of the start and slower than this
        (the mission's velocity is differentiated mocap, a few cm/s of noise).
    """

    speed_m_s: float = 1.5
    k_p: float = 6.0
    k_v: float = 5.0
    k_i: float = 4.0
    integral_limit: float = 3.0
    hold_s: float = 1.0
    tolerance_m: float = 0.05
    still_m_s: float = 0.2


class Staging:
    """Acceleration commands from the pad to ``target`` until the transmitter is still there."""

    def __init__(self, target: NDArray[np.float64], config: StagingConfig = StagingConfig()) -> None:
        self.target = np.asarray(target, float)
        self.config = config
        self._origin: NDArray[np.float64] | None = None
        self._t0_us = 0
        self._duration_s = 0.0
        self.done_us: int | None = None
        self._integral = np.zeros(3)
        self._last_us: int | None = None

    def command(self, t_us: int, p: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """u, m/s^2, world ENU, (3,) at ``t_us`` for position ``p`` and velocity ``v``."""
        c = self.config
        if self._origin is None:
            self._origin, self._t0_us = p.copy(), t_us
            self._duration_s = max(3.0, float(np.linalg.norm(self.target - p)) / c.speed_m_s)
        t = (t_us - self._t0_us) * 1e-6
        ref = [minimum_jerk(float(a), float(b), self._duration_s, t) for a, b in zip(self._origin, self.target)]
        r, dr, ddr = (np.array(col) for col in zip(*ref))
        if self._last_us is not None:
            bound = c.integral_limit / c.k_i
            self._integral = np.clip(self._integral + (r - p) * ((t_us - self._last_us) * 1e-6), -bound, bound)
        self._last_us = t_us
        close = np.linalg.norm(p - self.target) < c.tolerance_m and np.linalg.norm(v) < c.still_m_s
        if self.done_us is None and t >= self._duration_s + c.hold_s and close:
            self.done_us = t_us
        return ddr + c.k_p * (r - p) + c.k_v * (dr - v) + c.k_i * self._integral
