"""Geometric tracking controller on SO(3), (2.32)-(2.40).

Produces collective thrust F and body moment M (thrust/moment interface) from
the reference r_des and its derivatives, with the mode-dependent mass (2.34)
or an estimated mass.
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
        Diagonals of K_R, N m/rad, and K_Omega, N m s/rad, shape (3,)
        (0.25 and 0.17, Table 4.4).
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
    e_w = state.angular_velocity - omega_des  # (2.39)
    jmat = np.asarray(inertia, dtype=float)
    w = state.angular_velocity
    moment = -gains.k_r * e_r - gains.k_omega * e_w + np.cross(w, jmat @ w)  # (2.40)
    return ThrustMoment(thrust, moment, r_des_m)
