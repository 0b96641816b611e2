"""Geometric tracking controller on SO(3), (2.32)-(2.40).

Produces collective thrust F and body moment M (thrust/moment interface,
:func:`geometric_control`) from the reference r_des and its derivatives, with
the mode-dependent mass (2.34) or an estimated mass; or, for a flight stack that
takes thrust and body rates (PX4's offboard rate mode), F and the rate setpoint
Omega_cmd = Omega_des - K_Omega^-1 K_R e_R (:func:`geometric_rates`), which the
vehicle's rate loop M = Omega x J Omega - K_Omega (Omega - Omega_cmd) turns into
(2.40) itself (docs/lift.md, "Simulations of Sec. 2.5").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.lift.modes import LiftMode

_E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class GeometricGains:
    """Gains of (2.33) and (2.40).

    Attributes
    ----------
    k_p, k_v : ndarray
        Diagonals of K_p, N/m, and K_v, N s/m, shape (3,).
    k_r, k_omega : ndarray
        Diagonals of K_R, N m/rad, and K_Omega, N m s/rad, shape (3,). Table 4.4's
        0.25 and 0.17 are the gains of the data mule's controller (4.41), not of
        (2.40); lift.toml chooses these (and says why).
    """

    k_p: NDArray[np.float64]
    k_v: NDArray[np.float64]
    k_r: NDArray[np.float64]
    k_omega: NDArray[np.float64]


@dataclass(frozen=True)
class RigidBodyState:
    """Quadrotor state used by the controller.

    Attributes
    ----------
    position, velocity : ndarray
        r_q, m, and v_q, m/s; ENU; shape (3,).
    rotation : ndarray
        R, body (FLU) to world, shape (3, 3).
    angular_velocity : ndarray
        Omega, rad/s, body frame, shape (3,).
    """

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    rotation: NDArray[np.float64]
    angular_velocity: NDArray[np.float64]


@dataclass(frozen=True)
class ThrustMoment:
    """Control input u = [F, M^T]^T of H, Sec. 2.3.

    Attributes
    ----------
    thrust : float
        F, N.
    moment : ndarray
        M, N m, body frame, shape (3,).
    rotation_des : ndarray
        R_des of (2.36), shape (3, 3).
    """

    thrust: float
    moment: NDArray[np.float64]
    rotation_des: NDArray[np.float64]


def hat(v: ArrayLike) -> NDArray[np.float64]:
    """Hat map R^3 -> so(3): hat(a) b = a x b, Sec. 2.1.1."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(m: ArrayLike) -> NDArray[np.float64]:
    """Vee map so(3) -> R^3, inverse of :func:`hat`."""
    a = np.asarray(m, dtype=float)
    return np.array([a[2, 1], a[0, 2], a[1, 0]])


def system_mass(mode: LiftMode, quad_mass: float, load_mass: float) -> float:
    """Mode-dependent mass m~ of (2.34): m_q in Setup, m_q + m_l otherwise."""
    return quad_mass if mode == LiftMode.SETUP else quad_mass + load_mass


def desired_rotation(z_b_des: ArrayLike, yaw: float = 0.0) -> NDArray[np.float64]:
    """R_des = [y x z, y, z] with y = z x x_des / ||z x x_des||, (2.36)."""
    z = np.asarray(z_b_des, dtype=float)
    x_c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    y = np.cross(z, x_c)
    y = y / np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])


def geometric_control(
    state: RigidBodyState,
    r_des: ArrayLike,
    v_des: ArrayLike,
    a_des: ArrayLike,
    j_des: ArrayLike,
    mass: float,
    inertia: ArrayLike,
    gains: GeometricGains,
    gravity: float = 9.81,
) -> ThrustMoment:
    """Thrust and moment of the geometric controller, (2.32)-(2.40).

    Parameters
    ----------
    state : RigidBodyState
    r_des, v_des, a_des, j_des : array_like
        Reference position, velocity, acceleration and jerk, ENU, shape (3,).
    mass : float
        m~ of (2.34) or the estimate of (2.43), kg.
    inertia : array_like
        J, kg m^2, shape (3, 3).
    gains : GeometricGains
    gravity : float
        g, m/s^2.

    Notes
    -----
    h_omega of (2.38) is taken with the jerk of the reference (the text prints
    the second derivative, which does not give an angular rate).
    """
    out = geometric_rates(state, r_des, v_des, a_des, j_des, mass, gains, gravity)
    e_w = state.angular_velocity - out.omega_des  # (2.39)
    jmat = np.asarray(inertia, dtype=float)
    w = state.angular_velocity
    moment = -gains.k_r * out.e_r - gains.k_omega * e_w + np.cross(w, jmat @ w)  # (2.40)
    return ThrustMoment(out.thrust, moment, out.rotation_des)


@dataclass(frozen=True)
class ThrustRates:
    """Thrust and body-rate setpoint of the geometric controller (rate interface).

    Attributes
    ----------
    thrust : float
        F of (2.35), N.
    body_rate : ndarray
        Omega_cmd = Omega_des - K_Omega^-1 K_R e_R, rad/s, body FLU, shape (3,).
    rotation_des : ndarray
        R_des of (2.36), shape (3, 3).
    e_r : ndarray
        Attitude error (2.37), shape (3,).
    omega_des : ndarray
        Omega_des of (2.38) in the body frame, rad/s, shape (3,).
    """

    thrust: float
    body_rate: NDArray[np.float64]
    rotation_des: NDArray[np.float64]
    e_r: NDArray[np.float64]
    omega_des: NDArray[np.float64]


def geometric_rates(
    state: RigidBodyState,
    r_des: ArrayLike,
    v_des: ArrayLike,
    a_des: ArrayLike,
    j_des: ArrayLike,
    mass: float,
    gains: GeometricGains,
    gravity: float = 9.81,
) -> ThrustRates:
    """Thrust (2.35) and the body-rate setpoint with which a rate loop applies (2.40).

    A rate loop M = Omega x J Omega - K_Omega (Omega - Omega_cmd) with
    Omega_cmd = Omega_des - K_Omega^-1 K_R e_R gives
    M = -K_R e_R - K_Omega e_Omega + Omega x J Omega, i.e. (2.40), when its K_Omega
    is ``gains.k_omega``. Arguments as :func:`geometric_control` (no inertia: the
    gyroscopic term is the rate loop's). h_omega of (2.38) uses the jerk.
    """
    e_p = state.position - np.asarray(r_des, dtype=float)  # (2.32)
    e_v = state.velocity - np.asarray(v_des, dtype=float)
    f_des = -gains.k_p * e_p - gains.k_v * e_v + mass * (gravity * _E3 + np.asarray(a_des, dtype=float))  # (2.33)
    r = state.rotation
    thrust = float(np.dot(f_des, r[:, 2]))  # (2.35)
    z_des = f_des / np.linalg.norm(f_des)
    r_des_m = desired_rotation(z_des)  # (2.36)
    e_r = 0.5 * vee(r_des_m.T @ r - r.T @ r_des_m)  # (2.37)
    j = np.asarray(j_des, dtype=float)
    h_w = mass / max(thrust, 1e-6) * (j - np.dot(z_des, j) * z_des)
    x_des, y_des = r_des_m[:, 0], r_des_m[:, 1]
    # (2.38) is a world-frame vector; the error (2.39) compares body rates.
    omega_des_world = -np.dot(h_w, y_des) * x_des + np.dot(h_w, x_des) * y_des
    omega_des = r.T @ omega_des_world
    body_rate = omega_des - gains.k_r / gains.k_omega * e_r
    return ThrustRates(thrust, body_rate, r_des_m, e_r, omega_des)
