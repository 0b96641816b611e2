"""Motion-capture output: a Vicon/OptiTrack-class stream of noisy, late, periodic poses.

Each mocap sample is the true pose plus white noise (position per axis; attitude as a small
body-frame rotation R_meas = R exp(hat(eta))), delivered ``latency_samples`` sample periods
late; between samples the output holds the last delivered one. The mocap period must be a
whole number of bus steps (integer time: the pose exists only at bus steps), so a rate that
does not divide the bus rate is refused. Values and sources: docs/vehicles.md,
"Realism models" (the dissertation's lab: "millimeter accuracy running at 100Hz", Sec. 2.6.2).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from bridge.params import param
from vehicles.noise.delay import DelayLine
from vehicles.so3 import cayley_so3


@dataclasses.dataclass(frozen=True)
class MocapParams:
    """Motion-capture stream (default: exact, every bus step, no latency).

    Attributes
    ----------
    rate_hz : int
        Sample rate, Hz; 0 means every bus step. 1e6 / rate_hz must be a whole number of bus steps.
    latency_samples : int
        Delay from the instant of a pose to its delivery, in sample periods.
    position_sigma_m : float
        Position noise per axis, m, 1 sigma, white from sample to sample.
    attitude_sigma_rad : float
        Attitude noise per body axis, rad, 1 sigma (small rotation, white).
    """

    rate_hz: int = param(0, unit="Hz", ge=0, doc="sample rate (0: every bus step)")
    latency_samples: int = param(0, ge=0, doc="delivery latency, sample periods")
    position_sigma_m: float = param(0.0, unit="m", ge=0, doc="position noise per axis, 1 sigma")
    attitude_sigma_rad: float = param(0.0, unit="rad", ge=0, doc="attitude noise per axis, 1 sigma")

    @functools.cached_property
    def enabled(self) -> bool:
        return (self.rate_hz > 0 or self.latency_samples > 0 or self.position_sigma_m > 0
                or self.attitude_sigma_rad > 0)

    def steps_per_sample(self, step_us: int) -> int:
        """Bus steps per mocap sample.

        Raises
        ------
        ValueError
            If the mocap period is not a whole number of microseconds and of bus steps.
        """
        if step_us <= 0:
            raise ValueError(f"step_us must be > 0, got {step_us}")
        if self.rate_hz == 0:
            return 1
        period_us, rest = divmod(1_000_000, self.rate_hz)
        if rest or period_us % step_us:
            raise ValueError(f"mocap rate {self.rate_hz} Hz is not a whole number of "
                             f"{step_us} us bus steps; use a rate that divides {1e6 / step_us:g} Hz")
        return period_us // step_us


@dataclasses.dataclass(frozen=True)
class MocapState:
    """Delay line and last delivered pose.

    Attributes
    ----------
    line : DelayLine
        Noisy samples (position (N, 3), rotation (N, 3, 3)) waiting for delivery.
    position : numpy.ndarray or None
        Last delivered position, m, ENU, shape (N, 3); None before the first sample.
    rotation : numpy.ndarray or None
        Last delivered attitude, body to world, shape (N, 3, 3).
    """

    line: DelayLine
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None


def initial_state(params: MocapParams) -> MocapState:
    return MocapState(DelayLine(params.latency_samples))


def step(params: MocapParams, state: MocapState, tick: int, step_us: int, position: np.ndarray,
         rotation: np.ndarray | None, rng: np.random.Generator
         ) -> tuple[MocapState, np.ndarray, np.ndarray | None, bool]:
    """The mocap output at bus step ``tick`` given the true pose at that step.

    Parameters
    ----------
    params : MocapParams
    state : MocapState
    tick : int
        Bus step index (0 at the start); a sample is taken when ``tick`` is a multiple of
        :meth:`MocapParams.steps_per_sample`.
    step_us : int
        Bus step, µs.
    position : numpy.ndarray
        True position, m, ENU, shape (N, 3).
    rotation : numpy.ndarray or None
        True attitude, body to world, shape (N, 3, 3); None for a body tracked by position
        only (the load ball), which then gets no attitude noise.
    rng : numpy.random.Generator
        Draws per sample: position noise (N, 3), then attitude noise (N, 3), each only if its
        sigma is > 0.

    Returns
    -------
    state : MocapState
    position, rotation : numpy.ndarray
        Delivered pose, shapes (N, 3) and (N, 3, 3); the inputs themselves when the model is off.
    fresh : bool
        Whether a new sample was delivered at this step (False: held from an earlier one).
    """
    if not params.enabled:
        return state, position, rotation, True
    every = params.steps_per_sample(step_us)
    if tick % every and state.position is not None:
        return state, state.position, state.rotation, False
    noisy_p = position
    if params.position_sigma_m > 0:
        noisy_p = position + params.position_sigma_m * rng.standard_normal(np.shape(position))
    noisy_r = rotation
    if params.attitude_sigma_rad > 0 and rotation is not None:
        eta = params.attitude_sigma_rad * rng.standard_normal(np.shape(position))
        noisy_r = rotation @ cayley_so3(eta)   # exp(hat(eta)) to rounding at these angles
    line, (out_p, out_r) = state.line.push((noisy_p, noisy_r))
    return MocapState(line, out_p, out_r), out_p, out_r, True
