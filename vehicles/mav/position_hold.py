"""Pure hold/track controllers the endpoint runs when the vehicle flies itself.

In Hold (AUTO_LOITER), Position, Takeoff and Land a PX4 vehicle closes its own position
loop; these functions do the same from the ground-truth snapshot and produce the AscTec
FCU inputs (roll, pitch, yaw rate, thrust) by dynamic inversion, (2.46)-(2.51):
the pseudo control ``a_q = a_ref + K_v (v_ref - v_q) + K_p (r_ref - r_q)`` (2.51) is
realised as PX4's cascade ``v_sp = v_ref + P_pos (r_ref - r)``, ``a_q = a_ref +
P_vel (v_sp - v)``, so ``K_p = P_vel P_pos`` and ``K_v = P_vel``; the specific force
``f = a_q + g e_3`` is then inverted with (2.50) in the yaw-aligned frame.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from bridge.geometry import euler_zxy_from_quaternion, heading_from_quaternion, wrap_pi
from vehicles.mav.types import VehicleSnapshot


@dataclasses.dataclass(frozen=True)
class HoldGains:
    """Gains and limits of the multicopter hold controller (PX4 MPC_*/MC_* parameters).

    Attributes
    ----------
    xy_p, z_p : float
        Position gains, 1/s (MPC_XY_P, MPC_Z_P).
    xy_vel_p, z_vel_p : float
        Velocity gains, 1/s (MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC).
    xy_vel_max, z_vel_max_up, z_vel_max_down : float
        Velocity setpoint bounds, m/s.
    thrust_hover : float
        Normalized thrust that balances gravity (MPC_THR_HOVER); thrust is taken as
        linear in the normalized command.
    tilt_max_rad : float
        Largest angle between thrust and world up, rad (MPC_TILTMAX_AIR).
    yaw_p : float
        Heading gain, 1/s (MC_YAW_P).
    yaw_rate_max_radps : float
        Yaw-rate bound, rad/s (MC_YAWRATE_MAX).
    gravity_mps2 : float
        g, m/s^2.
    """

    xy_p: float = 0.95
    z_p: float = 1.0
    xy_vel_p: float = 1.8
    z_vel_p: float = 4.0
    xy_vel_max: float = 12.0
    z_vel_max_up: float = 3.0
    z_vel_max_down: float = 1.5
    thrust_hover: float = 0.5
    tilt_max_rad: float = math.radians(45.0)
    yaw_p: float = 2.8
    yaw_rate_max_radps: float = math.radians(200.0)
    gravity_mps2: float = 9.81


def heading_rate(yaw_ref_rad: float, yaw_rad: float, gain: float, rate_max: float) -> float:
    """Yaw rate, rad/s (ENU), steering ``yaw_rad`` toward ``yaw_ref_rad`` the short way."""
    return float(np.clip(gain * wrap_pi(yaw_ref_rad - yaw_rad), -rate_max, rate_max))


def attitude_from_specific_force(f_world: np.ndarray, yaw_rad: float, tilt_max_rad: float,
                                 ) -> tuple[float, float, float]:
    """(2.50) generalised to any yaw: roll, pitch (z-x-y, rad) and |f| for force ``f``.

    Parameters
    ----------
    f_world : ndarray
        Desired specific force ``a_q + g e_3``, m/s^2, world ENU, shape (3,).
    yaw_rad : float
        Current heading, rad, ENU (the z-x-y yaw of (2.48)).
    tilt_max_rad : float
        The horizontal part of ``f`` is shortened so thrust stays within this tilt.
    """
    f = np.asarray(f_world, dtype=float).copy()
    f[2] = max(f[2], 0.1)  # never command thrust pointing down
    horizontal = math.hypot(f[0], f[1])
    limit = f[2] * math.tan(tilt_max_rad)
    if horizontal > limit:
        f[:2] *= limit / horizontal
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    f_x = c * f[0] + s * f[1]  # yaw-aligned frame, x forward
    f_y = -s * f[0] + c * f[1]
    norm = float(np.linalg.norm(f))
    pitch = math.asin(max(-1.0, min(1.0, f_x / norm)))
    roll = math.atan2(-f_y, f[2])
    return roll, pitch, norm


def velocity_setpoint(snapshot: VehicleSnapshot, position_ref_m: np.ndarray,
                      velocity_ref_mps: np.ndarray, gains: HoldGains) -> np.ndarray:
    """The position loop: ``v_sp = v_ref + P_pos (r_ref - r)``, bounded, m/s, ENU, shape (3,)."""
    e = np.asarray(position_ref_m, dtype=float) - snapshot.position_m
    v_sp = np.asarray(velocity_ref_mps, dtype=float) + np.array(
        [gains.xy_p * e[0], gains.xy_p * e[1], gains.z_p * e[2]])
    horizontal = math.hypot(v_sp[0], v_sp[1])
    if horizontal > gains.xy_vel_max:
        v_sp[:2] *= gains.xy_vel_max / horizontal
    v_sp[2] = float(np.clip(v_sp[2], -gains.z_vel_max_down, gains.z_vel_max_up))
    return v_sp


def quadrotor_track(snapshot: VehicleSnapshot, position_ref_m: np.ndarray,
                    velocity_ref_mps: np.ndarray, yaw_ref_rad: float, gains: HoldGains,
                    accel_ref_mps2: np.ndarray | None = None,
                    ) -> tuple[float, float, float, float]:
    """FCU inputs tracking a position/velocity reference, (2.50)-(2.51).

    Parameters
    ----------
    snapshot : VehicleSnapshot
        Current state (ENU/FLU).
    position_ref_m, velocity_ref_mps : ndarray
        Reference, m and m/s, world ENU, shape (3,).
    yaw_ref_rad : float
        Reference heading, rad, ENU.
    gains : HoldGains
    accel_ref_mps2 : ndarray, optional
        Feed-forward acceleration, m/s^2, world ENU, shape (3,).

    Returns
    -------
    tuple of float
        ``(roll_rad, pitch_rad, yaw_rate_radps, thrust_normalized)``.
    """
    v_sp = velocity_setpoint(snapshot, position_ref_m, velocity_ref_mps, gains)
    dv = v_sp - snapshot.velocity_mps
    a_q = np.array([gains.xy_vel_p * dv[0], gains.xy_vel_p * dv[1], gains.z_vel_p * dv[2]])
    if accel_ref_mps2 is not None:
        a_q = a_q + np.asarray(accel_ref_mps2, dtype=float)
    _, _, yaw = euler_zxy_from_quaternion(snapshot.attitude_q)
    f = a_q + np.array([0.0, 0.0, gains.gravity_mps2])
    roll, pitch, norm = attitude_from_specific_force(f, yaw, gains.tilt_max_rad)
    thrust = float(np.clip(norm / gains.gravity_mps2 * gains.thrust_hover, 0.0, 1.0))
    rate = heading_rate(yaw_ref_rad, yaw, gains.yaw_p, gains.yaw_rate_max_radps)
    return roll, pitch, rate, thrust


def rover_hold(snapshot: VehicleSnapshot, speed_p: float, accel_max: float,
               ) -> tuple[float, float]:
    """Unicycle (3.3) inputs ``(a_i, omega_i)`` that bring the rover to rest, heading kept."""
    psi = heading_from_quaternion(snapshot.attitude_q)
    speed = snapshot.velocity_mps[0] * math.cos(psi) + snapshot.velocity_mps[1] * math.sin(psi)
    return float(np.clip(-speed_p * speed, -accel_max, accel_max)), 0.0
