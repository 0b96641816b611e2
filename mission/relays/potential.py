"""Potential-field controllers of Sec. 3.1.2: ground sensors (3.5)-(3.11), Algorithm 3.1,
and the aerial relay (3.12)-(3.14). Pure functions of positions (x-y, m) and velocities.

Two printed signs are corrected (docs/relays.md, decisions):

* (3.11) prints omega_i = k1 [atan2(dU/dx, dU/dy) - theta_i]. atan2 takes (y, x), and the
  robot should turn toward the force F = -grad U (Sec. 3.1.2: "the artificial force induced
  by the potential"), so we use theta_des = atan2(-dU/dy, -dU/dx), with the heading error
  wrapped to (-pi, pi] so the robot turns the short way.
* (3.14) prints u_r = -k3 grad U_r + k4 q_r': with k4 > 0 that feeds the velocity back
  positively and the relay diverges; the damping term is -k4 q_r'.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bridge.geometry import heading_of_vector, wrap_pi
from mission.relays.obstacles import ConvexObstacle, TargetRegion

MIN_DISTANCE_M = 1e-3  # the repulsive potentials are evaluated no closer than this


@dataclass(frozen=True)
class SensorGains:
    """Parameters of the ground-sensor controller (Sec. 3.1.2-3.1.3).

    Attributes
    ----------
    beta : tuple of float
        beta_1 > beta_2 > beta_3 of Algorithm 3.1.
    k0, k1 : float
        Gains of (3.11): speed damping, 1/s, and heading, 1/s.
    delta_r : float
        Relay coverage radius delta_r, m (the cohesion threshold delta_r / 2 of (3.8)).
    d_osens : float
        Distance to a target's centre at which it is sensed, m ((3.6), Sec. 3.1.1).
    d_ocol : float
        Inter-sensor clearance distance of (3.8), m, measured between the two footprints
        (gap = centre distance - 2 footprint radii), so that the barrier of (3.8) sits at
        contact; d_ocol + 2 footprint radii < delta_r / 2.
    d_obj : float
        Influence distance of the obstacles in (3.10), m.
    footprint_radius_m : float
        Radius of the circle around the sensor platform g_i, m: rho_o and the
        sensor-sensor gap of (3.8) are measured from it.
    fixed_eta : tuple of float or None
        (eta_t, eta_c, eta_rep) of (3.25) (Sec. 3.2.4): fixed weights and no cohesion term
        (U_c only repels within d_ocol); None: Algorithm 3.1 and (3.7)-(3.8).
    """

    beta: tuple[float, float, float] = (0.295, 0.125, 0.105)
    k0: float = 0.75
    k1: float = 0.75
    delta_r: float = 1.0
    d_osens: float = 0.4
    d_ocol: float = 0.26
    d_obj: float = 0.3
    footprint_radius_m: float = 0.0716
    fixed_eta: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        b1, b2, b3 = self.beta
        if not b1 > b2 > b3 > 0:
            raise ValueError(f"Algorithm 3.1 needs beta_1 > beta_2 > beta_3 > 0, got {self.beta}")
        if not self.d_ocol + 2.0 * self.footprint_radius_m < self.delta_r / 2:
            raise ValueError(f"(3.8) needs d_ocol + 2 footprint radii < delta_r / 2 = {self.delta_r / 2:g} m "
                             f"(d_ocol is measured between footprints), got d_ocol = {self.d_ocol:g} m")


@dataclass(frozen=True)
class SensorTerms:
    """One evaluation of (3.5)-(3.10) for a sensor, for logs and tests.

    Attributes
    ----------
    gradient : ndarray
        grad U_i in x-y, shape (2,).
    eta : tuple of float
        eta_t, eta_c, eta_o from Algorithm 3.1.
    errors : tuple of float
        e_t, e_c, e_o of Algorithm 3.1, m.
    """

    gradient: NDArray[np.float64]
    eta: tuple[float, float, float]
    errors: tuple[float, float, float]


def scaling_factors(e_t: float, e_c: float, e_o: float,
                    beta: tuple[float, float, float]) -> tuple[float, float, float]:
    """Algorithm 3.1: (eta_t, eta_c, eta_o), the largest weight to the largest error."""
    b1, b2, b3 = beta
    if e_t >= e_c and e_t >= e_o:
        return (b1, b2, b3) if e_c >= e_o else (b1, b3, b2)
    if e_t < e_c and e_t >= e_o:
        return b2, b1, b3
    if e_t >= e_c and e_t < e_o:
        return b2, b3, b1
    return (b3, b1, b2) if e_c >= e_o else (b3, b2, b1)


def _repulsion(eta: float, rho: float, d0: float) -> float:
    """d/d rho of (1/2) eta (1/rho - 1/d0)^2 (negative: the potential falls with rho)."""
    rho = max(rho, MIN_DISTANCE_M)
    return -eta * (1.0 / rho - 1.0 / d0) / rho**2


def sensor_terms(q: ArrayLike, others: Sequence[ArrayLike], target: TargetRegion | None,
                 obstacles: Sequence[ConvexObstacle], gains: SensorGains) -> SensorTerms:
    """grad U_i of (3.5) at sensor position ``q`` with the weights of Algorithm 3.1.

    Parameters
    ----------
    q : array_like
        The sensor's position, m (x-y used).
    others : sequence of array_like
        The other sensors' positions, m.
    target : TargetRegion or None
        The target the team heads for (None: every target sensed, U_t = 0).
    obstacles : sequence of ConvexObstacle
    gains : SensorGains

    Notes
    -----
    With several other sensors e_c is the largest of the pairwise errors, and e_o uses the
    nearest obstacle, as Algorithm 3.1 writes rho_o(q) (docs/relays.md, decisions).
    Cohesion ((3.8), rho > delta_r / 2) is on centre distance, the relay covers centres;
    repulsion (rho <= d_ocol) is on the gap between the footprints, as for obstacles.
    """
    g = gains
    q = np.asarray(q, dtype=float)[:2]
    half = g.delta_r / 2.0
    # errors of Algorithm 3.1
    e_t, rho_t = 0.0, 0.0
    if target is not None:
        rho_t = math.hypot(*(q - target.centre))
        e_t = abs(rho_t - g.d_osens) if rho_t >= g.d_osens else 0.0
    pairs = []
    e_c = 0.0
    for other in others:
        delta = q - np.asarray(other, dtype=float)[:2]
        rho = math.hypot(*delta)
        gap = rho - 2.0 * g.footprint_radius_m
        pairs.append((delta, rho, gap))
        if rho > half:
            e_c = max(e_c, abs(rho - half))
        elif gap <= g.d_ocol:
            e_c = max(e_c, abs(gap - g.d_ocol))
    near = []
    for o in obstacles:
        rho_o = o.closest_point(q)[1] - g.footprint_radius_m
        near.append((o, rho_o))
    rho_min = min((r for _, r in near), default=math.inf)
    e_o = abs(rho_min - g.d_obj) if rho_min <= g.d_obj else 0.0
    eta_t, eta_c, eta_o = scaling_factors(e_t, e_c, e_o, g.beta) if g.fixed_eta is None else g.fixed_eta
    # gradient of (3.6), (3.7)-(3.8), (3.9)-(3.10)
    grad = np.zeros(2)
    if target is not None and rho_t >= g.d_osens:
        grad += eta_t * (q - target.centre)
    for delta, rho, gap in pairs:
        if rho > half and g.fixed_eta is None:  # (3.25) has no cohesion term
            grad += eta_c * delta
        elif gap <= g.d_ocol:
            unit = delta / rho if rho > 0.0 else np.array([1.0, 0.0])
            grad += _repulsion(eta_c, gap, g.d_ocol) * unit
    for o, rho_o in near:
        if rho_o <= g.d_obj:
            grad += _repulsion(eta_o, rho_o, g.d_obj) * o.away(q)
    return SensorTerms(grad, (eta_t, eta_c, eta_o), (e_t, e_c, e_o))


def sensor_command(gradient: ArrayLike, speed: float, heading: float, gains: SensorGains) -> tuple[float, float]:
    """(3.11), with the heading law's sign corrected (module docstring): (a_i, omega_i)."""
    gx, gy = (float(v) for v in gradient)
    accel = -(math.cos(heading) * gx + math.sin(heading) * gy) - gains.k0 * speed
    if gx == 0.0 and gy == 0.0:
        return accel, 0.0
    desired = heading_of_vector((-gx, -gy))
    return accel, gains.k1 * wrap_pi(desired - heading)


@dataclass(frozen=True)
class RelayGains:
    """Parameters of the relay controller (3.12)-(3.14), Sec. 3.1.3.

    Attributes
    ----------
    eta_r : float
        Scaling of (3.13).
    k3, k4 : float
        Gains of (3.14): potential, and velocity damping, 1/s.
    delta_r : float
        Coverage radius, m: a sensor attracts the relay beyond delta_r / 2.
    """

    eta_r: float = 0.425
    k3: float = 0.95
    k4: float = 0.85
    delta_r: float = 1.0


def relay_gradient(q_r: ArrayLike, sensors: Sequence[ArrayLike], gains: RelayGains) -> NDArray[np.float64]:
    """grad U_r of (3.12)-(3.13) in x-y, shape (2,)."""
    q_r = np.asarray(q_r, dtype=float)[:2]
    grad = np.zeros(2)
    for s in sensors:
        delta = q_r - np.asarray(s, dtype=float)[:2]
        if math.hypot(*delta) >= gains.delta_r / 2.0:
            grad += gains.eta_r * delta
    return grad


def relay_command(q_r: ArrayLike, v_r: ArrayLike, sensors: Sequence[ArrayLike],
                  gains: RelayGains) -> NDArray[np.float64]:
    """(3.14) with the damping sign corrected: u_r = -k3 grad U_r - k4 q_r', x-y, shape (2,)."""
    return -gains.k3 * relay_gradient(q_r, sensors, gains) - gains.k4 * np.asarray(v_r, dtype=float)[:2]


class TargetSchedule:
    """The next-target rule: the team heads for tau_j until any sensor senses it, then tau_{j+1}.

    Sensed means within d_osens of the target's centre (Sec. 3.1.1, s_i in B(phi_tau,
    d_osens)). Every sensor's controller runs the same schedule on the same mocap poses,
    so they switch at the same step without exchanging messages.
    """

    def __init__(self, targets: Sequence[TargetRegion], d_osens: float) -> None:
        self.targets, self.d_osens = tuple(targets), d_osens
        self.index = 0
        self.sensed_us: list[int] = []

    @property
    def current(self) -> TargetRegion | None:
        return self.targets[self.index] if self.index < len(self.targets) else None

    def update(self, t_us: int, positions: Sequence[ArrayLike]) -> TargetRegion | None:
        """Advance past every target sensed at ``t_us``; the target to head for now."""
        while self.current is not None and any(
                math.hypot(*(np.asarray(p, float)[:2] - self.current.centre)) < self.d_osens for p in positions):
            self.sensed_us.append(int(t_us))
            self.index += 1
        return self.current


class RegionRoam:
    """Moving around inside an assigned target region once there (Sec. 3.2.5).

    "Once a sensor gets to its predefined target region, it continues moving around within
    the region" (Sec. 3.2.5); the text says no more. Read here: the sensor heads for the
    region's centre phi_tau as before; once within ``d_osens`` of its aim point it draws the
    next aim point uniformly in the region's disc, at least ``d_osens`` from where it is (so
    it moves), and heads there under the same (3.25) field; an aim point not reached within
    ``give_up_s`` (the other sensor of the region can stand on it: (3.8) keeps them d_ocol
    apart) is replaced the same way. The aim point is handed to (3.6) as a zero-radius
    :class:`TargetRegion` named after the region.
    """

    def __init__(self, region: TargetRegion, d_osens: float, rng: np.random.Generator,
                 give_up_s: float = 4.0) -> None:
        self.region, self.d_osens, self.rng = region, d_osens, rng
        self.give_up_us = round(give_up_s * 1e6)
        self.aim = region
        self.aimed_at_us: int | None = None  # when the current aim point was drawn (None: the centre)
        self.reached_us: int | None = None  # first time the region's centre was sensed
        self.aims_drawn = 0

    def _draw(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        for _ in range(100):
            radius = self.region.radius_m * math.sqrt(self.rng.random())
            angle = 2.0 * math.pi * self.rng.random()
            point = self.region.centre + radius * np.array([math.cos(angle), math.sin(angle)])
            if math.hypot(*(point - q)) >= self.d_osens:
                return point
        return self.region.centre  # a region smaller than d_osens: head back to the centre

    def update(self, t_us: int, position: ArrayLike) -> TargetRegion:
        """The aim point to head for now, given the sensor's position at ``t_us``."""
        q = np.asarray(position, float)[:2]
        reached = math.hypot(*(q - self.aim.centre)) < self.d_osens
        if reached and self.reached_us is None:
            self.reached_us = int(t_us)
        stale = self.aimed_at_us is not None and t_us - self.aimed_at_us >= self.give_up_us
        if reached or stale:
            self.aim = TargetRegion(self.region.name, self._draw(q), 0.0)
            self.aimed_at_us = int(t_us)
            self.aims_drawn += 1
        return self.aim
