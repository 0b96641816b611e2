"""Onboard attitude controller: the AscTec FCU's role (Sec. 2.6.1), run at 1 kHz.

Input is what the FCU takes, Upsilon = [phi, theta, psi_dot, F] (Sec. 2.6.1): roll and
pitch in rad in the z-x-y convention of (2.48), yaw rate in rad/s, collective thrust in N.
Output is the body moment M (N m).  The FCU itself is a black box in the dissertation;
we use the geometric attitude law (2.37)-(2.40) with a desired attitude built from the
commanded roll / pitch and a heading setpoint integrated from psi_dot (heading hold), and a
desired rate of psi_dot about z_W.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vehicles.params import QuadrotorParams
from vehicles.so3 import rotation_from_euler, vee


@dataclasses.dataclass(frozen=True, eq=False)
class AttitudeCommand:
    """Batched FCU setpoint Upsilon of Sec. 2.6.1 for N vehicles.

    Attributes
    ----------
    roll_rad : numpy.ndarray
        Desired roll phi, rad, z-x-y convention (2.48), shape (N,).
    pitch_rad : numpy.ndarray
        Desired pitch theta, rad, shape (N,).
    yaw_rate_rad_s : numpy.ndarray
        Desired yaw rate psi_dot about z_W, rad/s, shape (N,).
    thrust_n : numpy.ndarray
        Desired collective thrust F, N, shape (N,).
    armed : numpy.ndarray or None
        Motors enabled, bool, shape (N,); None means all armed.  Disarmed rotors spin down.
    """

    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray
    thrust_n: np.ndarray
    armed: np.ndarray | None = None

    @classmethod
    def hover(cls, params: QuadrotorParams, n: int, extra_mass_kg: float = 0.0) -> "AttitudeCommand":
        """Level attitude with thrust (m_q + extra) g for n vehicles."""
        zeros = np.zeros(n)
        thrust = np.full(n, (params.mass_kg + extra_mass_kg) * params.gravity_m_s2)
        return cls(zeros, zeros.copy(), zeros.copy(), thrust)


def desired_tilt(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Rx(phi) Ry(theta) of (2.48), the heading-free part of R_des, shape (N, 3, 3).

    R_des = Rz(psi_ref) Rx(phi) Ry(theta) with psi_ref the integrated heading setpoint.
    """
    zeros = np.zeros_like(roll)
    return rotation_from_euler(roll, pitch, zeros)


@dataclasses.dataclass(frozen=True, eq=False)
class AttitudeSetpoint:
    """Limited setpoint prepared once per bus step for the 1 kHz loop.

    Attributes
    ----------
    tilt_t : numpy.ndarray
        (Rx(phi) Ry(theta))^T, shape (N, 3, 3).
    yaw_rate_rad_s : numpy.ndarray
        psi_dot, rad/s, shape (N, 1).
    thrust_n : numpy.ndarray
        F, N, in [0, 4 f_max], zero when disarmed, shape (N,).
    k_r, k_omega : numpy.ndarray
        Gains of (2.40), shape (3,).
    """

    tilt_t: np.ndarray
    yaw_rate_rad_s: np.ndarray
    thrust_n: np.ndarray
    k_r: np.ndarray
    k_omega: np.ndarray


def prepare_setpoint(params: QuadrotorParams, command: AttitudeCommand) -> AttitudeSetpoint:
    """Limit the command (:func:`limit_command`) and precompute the tilt part of R_des."""
    roll, pitch, yaw_rate, thrust = limit_command(params, command)
    tilt_t = np.swapaxes(desired_tilt(roll, pitch), 1, 2).copy()
    return AttitudeSetpoint(tilt_t, yaw_rate[:, None], thrust, params.k_r, params.k_omega)


def attitude_moment(sp: AttitudeSetpoint, r: np.ndarray, omega: np.ndarray, gyro: np.ndarray,
                    cos_yaw: np.ndarray, sin_yaw: np.ndarray) -> np.ndarray:
    """Body moment M (N, 3), N m, of the attitude law (2.37)-(2.40).

    Parameters
    ----------
    sp : AttitudeSetpoint
        Prepared setpoint and gains.
    r : numpy.ndarray
        Current R, body to world, shape (N, 3, 3).
    omega : numpy.ndarray
        Current body rate Omega, rad/s, shape (N, 3).
    gyro : numpy.ndarray
        Omega x J Omega, N m, shape (N, 3) (the feed-forward term of (2.40)).
    cos_yaw, sin_yaw : numpy.ndarray
        Heading setpoint psi_ref of R_des = Rz(psi_ref) Rx(phi) Ry(theta), shape (N, 1);
        the FCU integrates psi_ref from the yaw-rate command (heading hold at zero rate).
    """
    c, s = cos_yaw, sin_yaw
    y = np.empty_like(r)                        # Rz(psi_ref)^T R
    y[:, 0] = c * r[:, 0] + s * r[:, 1]
    y[:, 1] = c * r[:, 1] - s * r[:, 0]
    y[:, 2] = r[:, 2]
    m = np.matmul(sp.tilt_t, y)                 # R_des^T R
    e_r = 0.5 * vee(m - np.swapaxes(m, 1, 2))   # (2.37)
    e_omega = omega - sp.yaw_rate_rad_s * r[:, 2]   # Omega_d = psi_dot R^T z_W, (2.38)-(2.39)
    return gyro - sp.k_r * e_r - sp.k_omega * e_omega  # (2.40)


def limit_command(params: QuadrotorParams, command: AttitudeCommand
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Clip the setpoint to the FCU's envelope: tilt, yaw rate, thrust in [0, 4 f_max]."""
    tilt = params.max_tilt_rad
    roll = np.clip(np.asarray(command.roll_rad, dtype=float), -tilt, tilt)
    pitch = np.clip(np.asarray(command.pitch_rad, dtype=float), -tilt, tilt)
    yaw_rate = np.clip(np.asarray(command.yaw_rate_rad_s, dtype=float),
                       -params.max_yaw_rate_rad_s, params.max_yaw_rate_rad_s)
    thrust = np.clip(np.asarray(command.thrust_n, dtype=float), 0.0, params.max_total_thrust_n)
    if command.armed is not None:
        thrust = np.where(command.armed, thrust, 0.0)
    return roll, pitch, yaw_rate, thrust
