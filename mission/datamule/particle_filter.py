"""SIR particle filter of the ground receiver, Algorithms 4.1-4.2, (4.12), (4.17)-(4.20).

The state of a particle is x = [x_Rx, y_Rx, theta] (m, m, rad, world ENU); the receiver
moves by (4.12) at a known constant speed v with turn rate omega. Each update:

1. predict (Alg. 4.1 line 2): every particle moves by (4.12) with its own turn rate
   omega_i = z_omega + sigma_omega eps_i, a draw from p(omega | z_omega) (decision P1 in
   docs/datamule.md: as printed every particle got the same z_omega, which never spreads
   the cloud and impoverishes it after the first resampling);
2. weight (lines 3-7): w_i <- w_i N(z; h(x_i, y), Sigma), (4.19)-(4.20), computed in the
   log domain and normalised (the Gaussian's constant cancels in the normalisation);
   the bearing innovation is wrapped to (-pi, pi];
3. resample (lines 8-10) when N_eff = 1 / sum w_i^2 < N_th: systematic resampling,
   Alg. 4.2 with its three corrections (c_1 = w_1, weights 1/N afterwards, the copy made
   from the old set rather than in place; decision P2).

:class:`ParticleFilter` is the vectorised filter (numpy over the N particles);
:func:`particle_filter_loop` is the straightforward per-particle Python loop of the same
update, the benchmark baseline and the test oracle: given the same draws both give the
same particles and weights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bridge.geometry import wrap_pi


@dataclass(frozen=True)
class FilterConfig:
    """Parameters of the filter (Table 4.2 and Sec. 4.2.5).

    Attributes
    ----------
    n : int
        Number of particles N.
    n_threshold : float
        Resampling threshold N_th on N_eff.
    sigma_r : float
        Range noise sigma_r, m, (4.15).
    sigma_b : float
        Bearing noise sigma_b, rad, (4.16).
    sigma_omega : float
        Turn-rate noise sigma_omega, rad/s, (4.14).
    speed : float
        Receiver speed v, m/s, (4.12).
    dt : float
        Time step tau, s.
    """

    n: int = 2000
    n_threshold: float = 1000.0
    sigma_r: float = math.sqrt(0.5)
    sigma_b: float = math.sqrt(0.5)
    sigma_omega: float = math.sqrt(0.5)
    speed: float = 12.0
    dt: float = 0.01


def measurement_model(particles: NDArray[np.float64], p_tx: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """h(x, y) of (4.17): horizontal range (4.15), m, and bearing (4.16), rad, per particle.

    The bearing is the four-quadrant arctan (the printed arctan of a quotient is ambiguous
    by pi).
    """
    dx = particles[:, 0] - p_tx[0]
    dy = particles[:, 1] - p_tx[1]
    return np.hypot(dx, dy), np.arctan2(dy, dx)


def systematic_resample_indices(weights: NDArray[np.float64], u1: float) -> NDArray[np.intp]:
    """Source index of every new particle, Alg. 4.2 (corrected), shape (N,).

    ``u1`` is the uniform draw in [0, 1/N). New particle j copies the first i with
    c_i >= u_j, c the CDF of the weights (c_1 = w_1), u_j = u_1 + (j - 1)/N.
    """
    n = weights.size
    cdf = np.cumsum(weights)
    cdf[-1] = 1.0  # rounding of the sum must not let u_N run past the end
    u = u1 + np.arange(n) / n
    return np.minimum(np.searchsorted(cdf, u, side="left"), n - 1)


class ParticleFilter:
    """The vectorised SIR filter (module docstring).

    Parameters
    ----------
    config : FilterConfig
    particles : ndarray
        Initial particles drawn from the prior, (N, 3); weights start at 1/N.
    """

    def __init__(self, config: FilterConfig, particles: NDArray[np.float64]) -> None:
        if particles.shape != (config.n, 3):
            raise ValueError(f"particles must have shape ({config.n}, 3), got {particles.shape}")
        self.config = config
        self.particles = np.array(particles, dtype=float)
        self.weights = np.full(config.n, 1.0 / config.n)
        self.resampled = 0
        self.updates = 0
        c = config
        self._inv_var = (1.0 / c.sigma_r**2, 1.0 / c.sigma_b**2)

    def update(self, z_omega: float, z: tuple[float, float], p_tx: NDArray[np.float64],
               omega_noise: NDArray[np.float64], u1: float) -> bool:
        """Algorithm 4.1 with the given draws; True when it resampled.

        ``omega_noise`` are N standard normal draws (the particles' turn-rate noise),
        ``u1`` a uniform draw in [0, 1) (scaled to [0, 1/N) for Alg. 4.2).
        """
        c, x = self.config, self.particles
        theta = x[:, 2].copy()
        step = c.dt * c.speed
        x[:, 0] += step * np.cos(theta)
        x[:, 1] += step * np.sin(theta)
        x[:, 2] += c.dt * (z_omega + c.sigma_omega * omega_noise)
        r, b = measurement_model(x, p_tx)
        e_r = z[0] - r
        e_b = wrap_pi(z[1] - b)
        with np.errstate(divide="ignore"):  # a weight that underflowed stays 0
            log_w = np.log(self.weights)
        log_w = log_w - 0.5 * (e_r * e_r * self._inv_var[0] + e_b * e_b * self._inv_var[1])
        log_w -= log_w.max()
        w = np.exp(log_w)
        w /= w.sum()
        self.weights = w
        self.updates += 1
        if 1.0 / np.dot(w, w) < c.n_threshold:
            idx = systematic_resample_indices(w, u1 / c.n)
            self.particles = x[idx]
            self.weights = np.full(c.n, 1.0 / c.n)
            self.resampled += 1
            return True
        return False

    def step(self, z_omega: float, z: tuple[float, float], p_tx: NDArray[np.float64],
             rng: np.random.Generator) -> NDArray[np.float64]:
        """One update drawing its noise from ``rng``; the estimate (4.18)."""
        self.update(z_omega, z, p_tx, rng.standard_normal(self.config.n), float(rng.random()))
        return self.estimate()

    def estimate(self) -> NDArray[np.float64]:
        """x~ of (4.18): weighted mean position and weighted circular mean heading, (3,)."""
        w, x = self.weights, self.particles
        theta = math.atan2(float(np.dot(w, np.sin(x[:, 2]))), float(np.dot(w, np.cos(x[:, 2]))))
        return np.array([float(np.dot(w, x[:, 0])), float(np.dot(w, x[:, 1])), theta])


def initial_particles(config: FilterConfig, z: tuple[float, float], p_tx: NDArray[np.float64],
                      heading_mean: float, heading_sigma: float,
                      rng: np.random.Generator) -> NDArray[np.float64]:
    """The prior: positions from the first range and bearing, heading N(mean, sigma^2).

    Each particle is p_Tx + r_i [cos b_i, sin b_i] with r_i ~ N(z_r, sigma_r^2) (clipped
    at 0) and b_i ~ N(z_b, sigma_b^2): the measurement's own uncertainty (decision P4).
    ``heading_sigma = inf`` draws the heading uniformly.
    """
    n = config.n
    r = np.maximum(z[0] + config.sigma_r * rng.standard_normal(n), 0.0)
    b = z[1] + config.sigma_b * rng.standard_normal(n)
    if math.isinf(heading_sigma):
        theta = rng.uniform(-np.pi, np.pi, n)
    else:
        theta = heading_mean + heading_sigma * rng.standard_normal(n)
    return np.stack([p_tx[0] + r * np.cos(b), p_tx[1] + r * np.sin(b), theta], axis=1)


def particle_filter_loop(particles: list[list[float]], weights: list[float], config: FilterConfig,
                         z_omega: float, z: tuple[float, float], p_tx, omega_noise, u1: float
                         ) -> tuple[list[list[float]], list[float], bool]:
    """Algorithms 4.1-4.2 as printed (with the corrections), one particle at a time.

    Plain Python floats and lists; the same draws as :meth:`ParticleFilter.update`.
    Returns the new particles, weights and whether it resampled.
    """
    c = config
    n = len(particles)
    norm = 1.0 / (2.0 * math.pi * c.sigma_r * c.sigma_b)  # (4.20), d = 2, |Sigma| = sr^2 sb^2
    new = []
    w = []
    for i in range(n):
        xi, yi, ti = particles[i]
        xi += c.dt * c.speed * math.cos(ti)
        yi += c.dt * c.speed * math.sin(ti)
        ti += c.dt * (z_omega + c.sigma_omega * float(omega_noise[i]))
        dx, dy = xi - p_tx[0], yi - p_tx[1]
        e_r = z[0] - math.hypot(dx, dy)
        e_b = wrap_pi(z[1] - math.atan2(dy, dx))
        likelihood = norm * math.exp(-0.5 * (e_r * e_r / c.sigma_r**2 + e_b * e_b / c.sigma_b**2))
        new.append([xi, yi, ti])
        w.append(weights[i] * likelihood)
    total = 0.0
    for i in range(n):
        total += w[i]
    for i in range(n):
        w[i] /= total
    n_eff = 1.0 / sum(wi * wi for wi in w)
    if n_eff >= c.n_threshold:
        return new, w, False
    cdf = [w[0]]                      # Alg. 4.2 line 1, corrected: c_1 = w_1
    for i in range(1, n):
        cdf.append(cdf[i - 1] + w[i])
    cdf[-1] = 1.0
    out = []
    i = 0
    start = u1 / n
    for j in range(n):
        u = start + j / n
        while u > cdf[i] and i < n - 1:
            i += 1
        out.append(list(new[i]))      # copied from the old set, not overwritten in place
    return out, [1.0 / n] * n, True
