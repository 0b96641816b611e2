"""IMU noise (HIGHRES_IMU): white noise and bias random walk on accelerometer and gyro.

The continuous model is the Allan-variance one used by Kalibr and the PX4/RotorS Gazebo
IMU plugin, per axis:

    measured = true + b + n,      n white with density N,     db/dt = B w(t),

N the noise density (the Allan deviation's -1/2 slope at tau = 1 s, "angle/velocity
random walk") and B the bias random walk (its +1/2 slope). Sampled every dt:

    n_k ~ N(0, (N / sqrt(dt))^2),     b_{k+1} = b_k + B sqrt(dt) w_k,

so the sample variance of n is N^2 / dt and the bias variance grows as B^2 t. Values of the
``lab`` profile and their sources: docs/vehicles.md, "Realism models".
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from bridge.params import param


@dataclasses.dataclass(frozen=True)
class ImuNoiseParams:
    """Allan-style noise parameters of a 3-axis accelerometer and gyro (default: off).

    Attributes
    ----------
    accel_noise_density : float
        N_a, m/s^2/sqrt(Hz).
    accel_bias_random_walk : float
        B_a, m/s^3/sqrt(Hz).
    accel_turn_on_bias_sigma : float
        Standard deviation of the bias at switch-on (residual after calibration), m/s^2.
    gyro_noise_density : float
        N_g, rad/s/sqrt(Hz).
    gyro_bias_random_walk : float
        B_g, rad/s^2/sqrt(Hz).
    gyro_turn_on_bias_sigma : float
        Standard deviation of the gyro bias at switch-on, rad/s.
    """

    accel_noise_density: float = param(0.0, unit="m/s^2/sqrt(Hz)", ge=0,
                                       doc="accelerometer white-noise density")
    accel_bias_random_walk: float = param(0.0, unit="m/s^3/sqrt(Hz)", ge=0,
                                          doc="accelerometer bias random walk")
    accel_turn_on_bias_sigma: float = param(0.0, unit="m/s^2", ge=0,
                                            doc="accelerometer bias at switch-on, 1 sigma")
    gyro_noise_density: float = param(0.0, unit="rad/s/sqrt(Hz)", ge=0,
                                      doc="gyro white-noise density")
    gyro_bias_random_walk: float = param(0.0, unit="rad/s^2/sqrt(Hz)", ge=0,
                                         doc="gyro bias random walk")
    gyro_turn_on_bias_sigma: float = param(0.0, unit="rad/s", ge=0,
                                           doc="gyro bias at switch-on, 1 sigma")

    @functools.cached_property
    def enabled(self) -> bool:
        return any(getattr(self, f.name) > 0 for f in dataclasses.fields(self))

    def white_sigma(self, dt_s: float) -> tuple[float, float]:
        """Per-sample white-noise standard deviations (accel m/s^2, gyro rad/s) at period ``dt_s``."""
        return self.accel_noise_density / math.sqrt(dt_s), self.gyro_noise_density / math.sqrt(dt_s)

    def bias_step_sigma(self, dt_s: float) -> tuple[float, float]:
        """Per-sample bias increments' standard deviations (accel m/s^2, gyro rad/s)."""
        return self.accel_bias_random_walk * math.sqrt(dt_s), self.gyro_bias_random_walk * math.sqrt(dt_s)


@dataclasses.dataclass(frozen=True)
class ImuNoiseState:
    """Current biases.

    Attributes
    ----------
    accel_bias : numpy.ndarray
        m/s^2, body frame (FLU), shape (N, 3).
    gyro_bias : numpy.ndarray
        rad/s, body frame (FLU), shape (N, 3).
    """

    accel_bias: np.ndarray
    gyro_bias: np.ndarray


def initial_state(params: ImuNoiseParams, count: int, rng: np.random.Generator) -> ImuNoiseState:
    """Turn-on biases of ``count`` IMUs (exactly zero when the model is off; then no draws)."""
    if not params.enabled:
        return ImuNoiseState(np.zeros((count, 3)), np.zeros((count, 3)))
    accel = params.accel_turn_on_bias_sigma * rng.standard_normal((count, 3))
    gyro = params.gyro_turn_on_bias_sigma * rng.standard_normal((count, 3))
    return ImuNoiseState(accel, gyro)


def measure(params: ImuNoiseParams, state: ImuNoiseState, specific_force: np.ndarray,
            angular_rate: np.ndarray, dt_s: float, rng: np.random.Generator
            ) -> tuple[ImuNoiseState, np.ndarray, np.ndarray]:
    """One IMU sample: the true values plus bias and white noise; then the bias walks.

    Parameters
    ----------
    params : ImuNoiseParams
    state : ImuNoiseState
        Biases at this sample.
    specific_force : numpy.ndarray
        True specific force, m/s^2, body frame, shape (N, 3) (``specific_force_body``).
    angular_rate : numpy.ndarray
        True body rate, rad/s, body frame, shape (N, 3).
    dt_s : float
        Sample period, s (the HIGHRES_IMU stream period), > 0.
    rng : numpy.random.Generator
        Draws, in order: accel white, gyro white, accel bias step, gyro bias step, each (N, 3).

    Returns
    -------
    state : ImuNoiseState
        Biases at the next sample.
    accel, gyro : numpy.ndarray
        Measured specific force (m/s^2) and rate (rad/s), shape (N, 3). With the model off
        they are the inputs themselves, unchanged.
    """
    if not params.enabled:
        return state, specific_force, angular_rate
    if dt_s <= 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    shape = np.shape(specific_force)
    accel_white, gyro_white = params.white_sigma(dt_s)
    accel_walk, gyro_walk = params.bias_step_sigma(dt_s)
    accel = specific_force + state.accel_bias + accel_white * rng.standard_normal(shape)
    gyro = angular_rate + state.gyro_bias + gyro_white * rng.standard_normal(shape)
    next_state = ImuNoiseState(state.accel_bias + accel_walk * rng.standard_normal(shape),
                               state.gyro_bias + gyro_walk * rng.standard_normal(shape))
    return next_state, accel, gyro
