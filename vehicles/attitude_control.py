"""Onboard attitude controller: the AscTec FCU's role (Sec. 2.6.1), run at 1 kHz.

Input is what the FCU takes, Upsilon = [phi, theta, psi_dot, F] (Sec. 2.6.1): roll and
pitch in rad in the z-x-y convention of (2.48), yaw rate in rad/s, collective thrust in N.
Output is the body moment M (N m).  The FCU itself is a black box in the dissertation;
we use the geometric attitude law (2.37)-(2.40) with a desired attitude built from the
commanded roll / pitch and a heading setpoint integrated from psi_dot (heading hold), and a
desired rate of psi_dot about z_W.

Rate mode (PX4's offboard body-rate input, SET_ATTITUDE_TARGET with ATTITUDE_IGNORE): the
command carries body rates Omega_cmd and thrust, and the FCU's rate loop applies

    M = Omega x J Omega - K_Omega (Omega - Omega_cmd),

the K_Omega and feed-forward part of (2.40); a mission sending
Omega_cmd = Omega_des - K_Omega^-1 K_R e_R gets (2.40) itself (docs/lift.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bridge.geometry import rotation_from_euler_zxy
from vehicles.params import QuadrotorParams
from vehicles.so3 import vee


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
    body_rate_rad_s : numpy.ndarray or None
        Rate mode: body-rate setpoint Omega_cmd, rad/s, body FLU, shape (N, 3); rows with
        NaN (or None for all) fly the attitude mode from roll, pitch and yaw rate.  In rate
        mode ``yaw_rate_rad_s`` is ignored and there is no tilt limit (as PX4's rate mode).
    """

    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray
    thrust_n: np.ndarray
    armed: np.ndarray | None = None
    body_rate_rad_s: np.ndarray | None = None

    def rate_mode(self) -> np.ndarray | None:
        """Rows in rate mode, bool, shape (N,); None when no row is."""
        if self.body_rate_rad_s is None:
            return None
        rows = np.isfinite(np.asarray(self.body_rate_rad_s, dtype=float)).all(axis=1)
        return rows if rows.any() else None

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
    return rotation_from_euler_zxy(roll, pitch, zeros)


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
    rate_mode : numpy.ndarray or None
        Rows in rate mode, bool, shape (N, 1); None when none is.
    body_rate_rad_s : numpy.ndarray or None
        Omega_cmd of the rate-mode rows (zero elsewhere), rad/s, shape (N, 3).
    """

    tilt_t: np.ndarray
    yaw_rate_rad_s: np.ndarray
    thrust_n: np.ndarray
    k_r: np.ndarray
    k_omega: np.ndarray
    rate_mode: np.ndarray | None = None
    body_rate_rad_s: np.ndarray | None = None


def prepare_setpoint(params: QuadrotorParams, command: AttitudeCommand) -> AttitudeSetpoint:
    """Limit the command (:func:`limit_command`) and precompute the tilt part of R_des."""
    roll, pitch, yaw_rate, thrust = limit_command(params, command)
    rows = command.rate_mode()
    rates = None
    if rows is not None:
        rates = np.where(rows[:, None], np.nan_to_num(np.asarray(command.body_rate_rad_s, dtype=float)), 0.0)
        rates[:, 2] = np.clip(rates[:, 2], -params.max_yaw_rate_rad_s, params.max_yaw_rate_rad_s)
        # the heading setpoint follows the body yaw rate in rate mode (bumpless back to attitude)
        yaw_rate = np.where(rows, rates[:, 2], yaw_rate)
        rows = rows[:, None]
    tilt_t = np.swapaxes(desired_tilt(roll, pitch), 1, 2).copy()
    return AttitudeSetpoint(tilt_t, yaw_rate[:, None], thrust, params.k_r, params.k_omega, rows, rates)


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
    moment = gyro - sp.k_r * e_r - sp.k_omega * e_omega  # (2.40)
    if sp.rate_mode is not None:
        rate_moment = gyro - sp.k_omega * (omega - sp.body_rate_rad_s)   # the rate loop
        moment = np.where(sp.rate_mode, rate_moment, moment)
    return moment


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
