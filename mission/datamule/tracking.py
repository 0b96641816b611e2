"""Tracking and pointing controller of Sec. 4.2.4: (4.21)-(4.34), Algorithm 4.5.

Pure functions of the transmitter's pose and the receiver estimate. The connectivity cone
C is estimated on the estimated receiver position (``channel.cone``: Alg. 4.3, the exact
closest point that replaces Alg. 4.4's 25 triangles, channel decision 9). The control law
is (4.22)-(4.24) with Table 4.2's matrix gains,

    u = K_p (p_ref - p_Tx) + K_v (v_ref - p_Tx'),

i.e. kappa -> K_p and nu -> -K_v: (4.22) as printed, u = nu (p' - v_ref) + F with nu > 0,
is positive velocity feedback (decision C1 in docs/datamule.md). :func:`acceleration_to_attitude`
turns u into roll, pitch and thrust for the quadrotor by dynamic inversion (2.50).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from channel.cone import ConnectivityCone, closest_point, cone_coordinates, in_cone
from channel.pointing import pan_tilt_towards
from mission.kit.inversion import InversionLimits, invert_dynamics

E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TrackingGains:
    """Table 4.2's controller gains.

    Attributes
    ----------
    k_p : ndarray
        Diagonal of K_p (kappa of (4.24)), 1/s^2, shape (3,).
    k_v : ndarray
        Diagonal of K_v (-nu of (4.22)), 1/s, shape (3,).
    """

    k_p: NDArray[np.float64]
    k_v: NDArray[np.float64]

    @classmethod
    def table_4_2(cls) -> TrackingGains:
        return cls(np.array([30.0, 30.0, 35.0]), np.array([8.5, 8.5, 8.5]))


@dataclass(frozen=True)
class TrackingCommand:
    """What Algorithm 4.5 outputs at one step.

    Attributes
    ----------
    u : ndarray
        Acceleration command, m/s^2, world ENU, (3,), (4.22).
    p_ref : ndarray
        Reference point, m, (3,), (4.34).
    v_ref : ndarray
        Reference velocity [v cos theta~, v sin theta~, 0], m/s, (3,).
    in_cone : bool
        Tx inside the estimated cone, Alg. 4.3.
    pan, tilt : float
        Gimbal angles, rad, world frame, (4.28) (0, 0 when the beam is off).
    h, r : float
        Height over the estimated receiver and distance from the cone axis, m, (4.25).
    """

    u: NDArray[np.float64]
    p_ref: NDArray[np.float64]
    v_ref: NDArray[np.float64]
    in_cone: bool
    pan: float
    tilt: float
    h: float
    r: float


def inner_cone(cone: ConnectivityCone, margin_m: float) -> tuple[ConnectivityCone, float]:
    """The cone whose surface lies ``margin_m`` inside ``cone``'s, and its apex height, m.

    Same half-angle; the apex is raised by margin / sin(Psi_C) (which moves the slant
    surface inwards by the margin along its normal) and the top lowered by the margin.
    """
    if margin_m <= 0.0:
        return cone, 0.0
    lift = margin_m / math.sin(cone.half_angle_rad)
    height = cone.height_m - margin_m - lift
    if height <= 0.0:
        raise ValueError(f"margin {margin_m} m leaves no cone inside (h_C = {cone.height_m:.3f} m)")
    radius = height * math.tan(cone.half_angle_rad)
    return ConnectivityCone(math.hypot(radius, height), cone.half_angle_rad, radius, height), lift


def tracking_command(p_tx: ArrayLike, v_tx: ArrayLike, estimate: ArrayLike, speed: float,
                     cone: ConnectivityCone, gains: TrackingGains, point_at: ArrayLike | None = None,
                     point_outside_cone: bool = True, approach_margin_m: float = 0.0,
                     max_approach_speed_m_s: float = math.inf) -> TrackingCommand:
    """Algorithm 4.5 lines 2-15 for the receiver estimate x~ = [x, y, theta] (4.21).

    Parameters
    ----------
    p_tx, v_tx : position (m) and velocity (m/s) of Tx, world ENU, (3,).
    estimate : x~ of the particle filter, (3,).
    speed : the receiver's speed v, m/s.
    point_at : where the gimbal points (4.28), m, (3,); default the estimated receiver
        (Alg. 4.5 line 8 has the true y_Rx, x_Rx: pass the truth to reproduce that).
    point_outside_cone : point the gimbal also outside the cone (line 12 sets 0, 0).
    approach_margin_m : outside the cone, aim at the closest point of the cone shrunk by
        this margin (:func:`inner_cone`) instead of the cone's own surface, and inside it
        keep the axis point at least this far below the top, h_C (0: (4.27), (4.33) as
        printed, whose equilibria are on the surface; decision C3).
    max_approach_speed_m_s : bound on the speed relative to v_ref that the position term
        asks for. (4.22) is u = K_v (v_ref + K_v^-1 K_p (p_ref - p) - p'); the bound limits
        |K_v^-1 K_p (p_ref - p)|, so u is (4.22) exactly while the term is below it
        (inf: always; decision C4).
    """
    p_tx, v_tx = np.asarray(p_tx, float), np.asarray(v_tx, float)
    est = np.asarray(estimate, float)
    p_rx = np.array([est[0], est[1], 0.0])
    h, r = (float(v) for v in cone_coordinates(p_tx, p_rx))
    inside = bool(in_cone(cone, h, r))
    if inside:
        p_ref = p_rx + min(h, cone.height_m - approach_margin_m) * E3       # (4.27)
    else:
        target_cone, lift = inner_cone(cone, approach_margin_m)
        p_ref = closest_point(target_cone, p_tx, p_rx + lift * E3)           # (4.33)
    if inside or point_outside_cone:
        target = p_rx if point_at is None else np.asarray(point_at, float)
        pan, tilt = (float(v) for v in pan_tilt_towards(p_tx, target))     # (4.28)
    else:
        pan, tilt = 0.0, 0.0
    v_ref = np.array([speed * math.cos(est[2]), speed * math.sin(est[2]), 0.0])
    approach = gains.k_p / gains.k_v * (p_ref - p_tx)
    norm = float(np.linalg.norm(approach))
    if norm > max_approach_speed_m_s:
        approach *= max_approach_speed_m_s / norm
    u = gains.k_v * (v_ref + approach - v_tx)                               # (4.22)-(4.24)
    return TrackingCommand(u, p_ref, v_ref, inside, pan, tilt, h, r)


@dataclass(frozen=True)
class InversionConfig:
    """How an acceleration command becomes an attitude/thrust setpoint.

    Attributes
    ----------
    quad_mass : float
        m_q, kg (Table 4.4).
    max_total_thrust_n : float
        Thrust of normalized command 1, N.
    max_tilt_rad : float
        Tilt limit of the inversion, rad (keep below the vehicle's MPC_TILTMAX_AIR).
    linear_drag_n_s_per_m : float
        Horizontal rotor drag the inversion cancels, N s/m (0: none).
    form_drag_kg_per_m : float
        Quadratic (form) drag coefficient rho C_d A / 2 the inversion cancels, kg/m.
    k_yaw : float
        Yaw hold, 1/s (the transmitter's heading is free: the gimbal points).
    gravity : float
    """

    quad_mass: float = 0.531
    max_total_thrust_n: float = 14.4
    max_tilt_rad: float = math.radians(55.0)
    linear_drag_n_s_per_m: float = 0.0
    form_drag_kg_per_m: float = 0.0
    k_yaw: float = 1.0
    gravity: float = 9.81


def drag_estimate(v_tx: ArrayLike, rotation: ArrayLike, config: InversionConfig) -> NDArray[np.float64]:
    """The modelled drag force on Tx, N, world ENU, (3,): rotor drag in the body frame,
    -R diag(c, c, 0) R^T v, plus form drag -k |v| v (the lab profile's model, still air)."""
    v, rot = np.asarray(v_tx, float), np.asarray(rotation, float)
    body = rot.T @ v
    body[2] = 0.0
    return -config.linear_drag_n_s_per_m * (rot @ body) - config.form_drag_kg_per_m * float(np.linalg.norm(v)) * v


def acceleration_to_attitude(u: ArrayLike, v_tx: ArrayLike, rotation: ArrayLike, yaw: float,
                             config: InversionConfig) -> tuple[float, float, float, float]:
    """Roll, pitch (rad), yaw rate (rad/s) and normalized thrust that realise u, (2.50).

    The point-mass model (4.13) has no drag; the flown vehicle has, so the modelled drag
    (:func:`drag_estimate`, ``rotation`` body -> world from the pose) is cancelled.
    """
    a = np.asarray(u, float) - drag_estimate(v_tx, rotation, config) / config.quad_mass
    limits = InversionLimits(max_tilt=config.max_tilt_rad)
    roll, pitch, thrust = invert_dynamics(a, np.zeros(3), config.quad_mass, yaw, config.gravity, limits)
    return roll, pitch, -config.k_yaw * yaw, min(max(thrust / config.max_total_thrust_n, 0.0), 1.0)
