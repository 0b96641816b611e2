"""First-order Gauss-Markov process, exactly discretised (wind gusts, slow biases).

The process dx/dt = -x / tau + sigma sqrt(2 / tau) w(t) (w white, unit density) has the
stationary standard deviation sigma and the autocorrelation sigma^2 exp(-|lag| / tau).
Sampled every dt it is exactly the AR(1) recursion

    x_{k+1} = a x_k + sigma sqrt(1 - a^2) w_k,    a = exp(-dt / tau),  w_k ~ N(0, 1),

so the statistics do not depend on the step (no Euler error). Every draw comes from the
``numpy.random.Generator`` passed in (the participant's ``context.rng(stream)``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from bridge.params import param


@dataclasses.dataclass(frozen=True)
class GaussMarkovState:
    """The process value.

    Attributes
    ----------
    value : numpy.ndarray
        x_k, in the unit of sigma, shape (N, D) (N vehicles, D axes).
    """

    value: np.ndarray


def gauss_markov_step(value: np.ndarray, sigma: np.ndarray | float, tau_s: np.ndarray | float,
                      dt_s: float, rng: np.random.Generator) -> np.ndarray:
    """One exact step of the recursion above, broadcasting ``sigma`` and ``tau_s``.

    Parameters
    ----------
    value : numpy.ndarray
        x_k, shape (N, D).
    sigma : float or numpy.ndarray
        Stationary standard deviation, unit of x, broadcastable to (N, D); >= 0.
    tau_s : float or numpy.ndarray
        Correlation time, s, broadcastable to (N, D); > 0.
    dt_s : float
        Step, s, > 0.
    rng : numpy.random.Generator
        Source of the N*D standard normal draws (always drawn, in C order).

    Returns
    -------
    numpy.ndarray
        x_{k+1}, shape (N, D).
    """
    if dt_s <= 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    a = np.exp(-dt_s / np.asarray(tau_s, dtype=float))
    w = rng.standard_normal(np.shape(value))
    return a * value + np.asarray(sigma, dtype=float) * np.sqrt(1.0 - a * a) * w


@dataclasses.dataclass(frozen=True)
class GaussMarkov:
    """A scalar-parameter first-order Gauss-Markov process, the same on every axis.

    Attributes
    ----------
    sigma : float
        Stationary standard deviation, unit of the process; 0 switches it off.
    tau_s : float
        Correlation time tau, s.
    """

    sigma: float = param(0.0, ge=0, doc="stationary standard deviation (0: off)")
    tau_s: float = param(1.0, unit="s", gt=0, doc="correlation time")

    @property
    def enabled(self) -> bool:
        return self.sigma > 0

    def initial(self, shape: tuple[int, ...], rng: np.random.Generator | None = None
                ) -> GaussMarkovState:
        """Zero, or a draw from the stationary distribution N(0, sigma^2) when ``rng`` is given.

        Parameters
        ----------
        shape : tuple of int
            (N, D).
        rng : numpy.random.Generator, optional
            Without it (or with the process off) the start is exactly zero.
        """
        if rng is None or not self.enabled:
            return GaussMarkovState(np.zeros(shape))
        return GaussMarkovState(self.sigma * rng.standard_normal(shape))

    def step(self, state: GaussMarkovState, dt_s: float, rng: np.random.Generator
             ) -> GaussMarkovState:
        """Advance by ``dt_s`` seconds; a process that is off returns ``state`` and draws nothing."""
        if not self.enabled:
            return state
        return GaussMarkovState(gauss_markov_step(state.value, self.sigma, self.tau_s, dt_s, rng))

    def correlation(self, lag_s: float) -> float:
        """Autocorrelation coefficient exp(-|lag| / tau) at ``lag_s`` seconds."""
        return math.exp(-abs(lag_s) / self.tau_s)
