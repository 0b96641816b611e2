"""Wind: a mean vector plus gusts, a first-order Gauss-Markov process per axis.

    v_wind = v_mean + g,    g_i first-order Gauss-Markov, std sigma_i, correlation time tau,

the first-order approximation of the Dryden spectrum (Dryden's longitudinal component is
exactly first order with tau = L_u / V for length scale L_u at airspeed V; MIL-F-8785C).
Each vehicle has its own gust state (N independent processes); the load takes the wind of
its quadrotor. Values and sources: docs/vehicles.md, "Realism models".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bridge.params import param
from vehicles.noise.gauss_markov import GaussMarkovState, gauss_markov_step


@dataclasses.dataclass(frozen=True)
class WindParams:
    """Mean wind and gusts (default: still air).

    Attributes
    ----------
    mean_m_s : tuple of 3 float
        Mean wind, m/s, ENU (the velocity of the air, not the direction it comes from).
    gust_sigma_m_s : tuple of 3 float
        Gust standard deviation per ENU axis, m/s (turbulence intensity times mean speed
        outdoors).
    correlation_time_s : float
        tau, s (Dryden: length scale / airspeed).
    """

    mean_m_s: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m/s", doc="mean wind, ENU")
    gust_sigma_m_s: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="m/s", ge=0, doc="gust standard deviation per ENU axis")
    correlation_time_s: float = param(1.0, unit="s", gt=0, doc="gust correlation time")

    @property
    def enabled(self) -> bool:
        return any(m != 0 for m in self.mean_m_s) or any(s > 0 for s in self.gust_sigma_m_s)

    @property
    def gusty(self) -> bool:
        return any(s > 0 for s in self.gust_sigma_m_s)

    @classmethod
    def dryden_time(cls, length_scale_m: float, airspeed_m_s: float) -> float:
        """tau = L / V, s, for a turbulence length scale and an airspeed (> 0)."""
        if length_scale_m <= 0 or airspeed_m_s <= 0:
            raise ValueError("length scale and airspeed must be > 0")
        return length_scale_m / airspeed_m_s


def initial_state(params: WindParams, count: int, rng: np.random.Generator) -> GaussMarkovState:
    """Gusts of ``count`` vehicles drawn from the stationary distribution (zero, no draws, if calm)."""
    if not params.gusty:
        return GaussMarkovState(np.zeros((count, 3)))
    return GaussMarkovState(np.asarray(params.gust_sigma_m_s) * rng.standard_normal((count, 3)))


def step(params: WindParams, state: GaussMarkovState, dt_s: float, rng: np.random.Generator
         ) -> GaussMarkovState:
    """Advance the gusts by ``dt_s`` seconds (N*3 draws; none without gusts)."""
    if not params.gusty:
        return state
    return GaussMarkovState(gauss_markov_step(state.value, np.asarray(params.gust_sigma_m_s),
                                              params.correlation_time_s, dt_s, rng))


def velocity(params: WindParams, state: GaussMarkovState) -> np.ndarray:
    """Air velocity at every vehicle, m/s, ENU, shape (N, 3)."""
    return np.asarray(params.mean_m_s, dtype=float) + state.value
