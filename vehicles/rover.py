"""Ground rover (OctoRoACH-sized mobile sensor) with the unicycle dynamics (3.3), batched.

State q_s = [x, y, v, theta] of Sec. 3.1.1, control u_s = [a, omega].  Per substep of
1 / physics_rate_hz the controls are held; the acceleration is limited so the speed ends
inside [min_speed, max_speed]; theta and v are then exact and the position integral
int v(t) [cos, sin](theta(t)) dt uses Simpson's rule (what RK4 reduces to here), error
O(h^5) per substep.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bridge.geometry import heading_of_vector, wrap_pi
from vehicles.params import RoverParams, substeps


@dataclasses.dataclass(frozen=True, eq=False)
class RoverState:
    """Batched rover state.

    Attributes
    ----------
    position : numpy.ndarray
        Platform frame origin, m, ENU, shape (N, 3); z is the (constant) ground height.
    heading_rad : numpy.ndarray
        theta, from x_W towards y_W, rad, shape (N,).
    speed_m_s : numpy.ndarray
        v, forward speed, m/s, shape (N,).
    """

    position: np.ndarray
    heading_rad: np.ndarray
    speed_m_s: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class RoverCommand:
    """Controls u_s of (3.3).

    Attributes
    ----------
    acceleration_m_s2 : numpy.ndarray
        a, m/s^2, shape (N,).
    turn_rate_rad_s : numpy.ndarray
        omega, rad/s, shape (N,).
    """

    acceleration_m_s2: np.ndarray
    turn_rate_rad_s: np.ndarray


def initial_rover_state(positions: np.ndarray, heading_rad: float | np.ndarray = 0.0,
                        speed_m_s: float | np.ndarray = 0.0) -> RoverState:
    """Rovers at ``positions`` (N, 2) or (N, 3), m ENU."""
    p = np.asarray(positions, dtype=float)
    p = p.reshape(-1, p.shape[-1])
    if p.shape[1] == 2:
        p = np.concatenate((p, np.zeros((p.shape[0], 1))), axis=1)
    n = p.shape[0]
    return RoverState(p, np.broadcast_to(np.asarray(heading_rad, float), (n,)).copy(),
                      np.broadcast_to(np.asarray(speed_m_s, float), (n,)).copy())


def step(params: RoverParams, state: RoverState, command: RoverCommand, dt_s: float,
         rng: np.random.Generator | None = None) -> RoverState:
    """Advance N rovers by ``dt_s`` under (3.3) with limits from ``params`` (pure)."""
    del rng
    n_sub = substeps(dt_s, params.physics_rate_hz)
    h = 1.0 / params.physics_rate_hz
    amax, wmax = params.max_acceleration_m_s2, params.max_turn_rate_rad_s
    a_cmd = np.clip(np.asarray(command.acceleration_m_s2, dtype=float), -amax, amax)
    omega = np.clip(np.asarray(command.turn_rate_rad_s, dtype=float), -wmax, wmax)
    x, y = state.position[:, 0].copy(), state.position[:, 1].copy()
    th, v = state.heading_rad.copy(), np.clip(state.speed_m_s, params.min_speed_m_s,
                                              params.max_speed_m_s)
    for _ in range(n_sub):
        a = np.clip(a_cmd, (params.min_speed_m_s - v) / h, (params.max_speed_m_s - v) / h)
        th_mid, th_end = th + 0.5 * h * omega, th + h * omega
        v_mid, v_end = v + 0.5 * h * a, v + h * a
        x = x + (h / 6.0) * (v * np.cos(th) + 4.0 * v_mid * np.cos(th_mid) + v_end * np.cos(th_end))
        y = y + (h / 6.0) * (v * np.sin(th) + 4.0 * v_mid * np.sin(th_mid) + v_end * np.sin(th_end))
        th, v = th_end, v_end
    th = wrap_pi(th)
    position = np.stack((x, y, state.position[:, 2]), axis=1)
    return RoverState(position, th, v)


def in_field_of_view(params: RoverParams, state: RoverState, points: np.ndarray) -> np.ndarray:
    """Whether points (M, 3) lie in each rover's forward sensor sector v_i (Sec. 3.1.1).

    The sector is planar: distance in the xy plane <= fov_range_m and bearing within
    fov_half_angle_rad of the heading.  Returns bool, shape (N, M).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    d = pts[None, :, :2] - state.position[:, None, :2]
    dist = np.linalg.norm(d, axis=2)
    bearing = wrap_pi(heading_of_vector(d) - state.heading_rad[:, None])
    return (dist <= params.fov_range_m) & ((np.abs(bearing) <= params.fov_half_angle_rad) | (dist == 0.0))


def footprint_corners(params: RoverParams, state: RoverState) -> np.ndarray:
    """Corners of the platform rectangle g_i in the xy plane, m, shape (N, 4, 2)."""
    hl, hw = 0.5 * params.length_m, 0.5 * params.width_m
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    c, s = np.cos(state.heading_rad), np.sin(state.heading_rad)
    rot = np.stack((np.stack((c, -s), axis=1), np.stack((s, c), axis=1)), axis=1)
    return state.position[:, None, :2] + np.einsum("nij,kj->nki", rot, local)


@dataclasses.dataclass(frozen=True, eq=False)
class RoverModel:
    """VehicleModel binding :class:`RoverParams` to :func:`step`."""

    params: RoverParams

    def step(self, state: RoverState, command: RoverCommand, dt_s: float,
             rng: np.random.Generator | None = None) -> RoverState:
        """Advance the batch by dt_s, see :func:`step`."""
        return step(self.params, state, command, dt_s, rng)
