"""The one place where world ENU <-> NED and body FLU <-> FRD conversions happen.

skyground's world frame is ENU with z up, as in the dissertation (the motion-capture frame
of Sec. 2.6, the planar frames of (3.3), the world frame of Sec. 4.3.2); bodies use FLU
(x forward, y left, z up), and R of (2.2) maps FLU to ENU. MAVLink, PX4 and every ground
tool use world NED (x north, y east, z down) and body FRD (x forward, y right, z down).

Both permutations are proper rotations by pi: ENU -> NED about (1, 1, 0)/sqrt(2), FLU -> FRD
about the x axis; each is its own inverse, so one function serves both directions. Angles:
in ENU/FLU yaw 0 faces east and grows counter-clockwise seen from above, and positive
z-y-x pitch tips the nose down; in NED/FRD yaw 0 faces north and grows clockwise, and
positive pitch raises the nose. Hence ``roll_frd = roll_flu``, ``pitch_frd = -pitch_flu``
and ``yaw_ned = pi/2 - yaw_enu``.

Vectors have shape ``(..., 3)``, quaternions ``(..., 4)`` (w, x, y, z), rotation matrices
``(..., 3, 3)``; see :mod:`bridge.geometry.rotations` for the conventions.
"""

from __future__ import annotations

import math

import numpy as np

from bridge.geometry.angles import wrap_pi
from bridge.geometry.rotations import _components, _pack, _product, _unit


def _constant(values) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.flags.writeable = False
    return out


T_ENU_NED = _constant([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Rotation taking ENU components to NED components and back: swap x and y, negate z."""
T_FLU_FRD = _constant(np.diag([1.0, -1.0, -1.0]))
"""Rotation taking FLU components to FRD components and back: negate y and z."""
_Q_ENU_NED = (0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0)
_Q_FLU_FRD = (0.0, 1.0, 0.0, 0.0)


_ENU_NED = ((1, 0, 2), _constant([1.0, 1.0, -1.0]))
_FLU_FRD = ((0, 1, 2), _constant([1.0, -1.0, -1.0]))


def _signed_permutation(v: np.ndarray, permutation: tuple, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"a {what} vector has 3 components, got shape {v.shape}")
    order, signs = permutation
    return v[..., order] * signs


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """World vectors (position m, velocity m/s, acceleration m/s^2), ENU -> NED, (..., 3).

    ``(x, y, z) -> (y, x, -z)``, an involution: the same function converts NED -> ENU.
    """
    return _signed_permutation(v, _ENU_NED, "world")


ned_to_enu = enu_to_ned


def flu_to_frd(v: np.ndarray) -> np.ndarray:
    """Body vectors (angular rate rad/s, specific force m/s^2, ...), FLU -> FRD, (..., 3).

    ``(x, y, z) -> (x, -y, -z)``, an involution: the same function converts FRD -> FLU.
    """
    return _signed_permutation(v, _FLU_FRD, "body")


frd_to_flu = flu_to_frd


def quaternion_enu_flu_to_ned_frd(q: np.ndarray) -> np.ndarray:
    """Attitude FLU -> ENU to attitude FRD -> NED, ``q_ned_frd = q_ned_enu q q_flu_frd``, (..., 4).

    Both factors are involutions, so the same function converts FRD -> NED to FLU -> ENU.
    """
    q = _components(np.asarray(q, dtype=float))
    return _pack(_unit(*_product(_product(_Q_ENU_NED, q), _Q_FLU_FRD)), (4,))


quaternion_ned_frd_to_enu_flu = quaternion_enu_flu_to_ned_frd


def rotation_enu_flu_to_ned_frd(r: np.ndarray) -> np.ndarray:
    """Rotation matrices FLU -> ENU to FRD -> NED, ``T_ENU_NED R T_FLU_FRD``, (..., 3, 3).

    An involution like :func:`quaternion_enu_flu_to_ned_frd`.
    """
    return T_ENU_NED @ np.asarray(r, dtype=float) @ T_FLU_FRD


rotation_ned_frd_to_enu_flu = rotation_enu_flu_to_ned_frd


def yaw_enu_to_ned(yaw_enu: float) -> float:
    """Heading, rad: ENU (0 east, counter-clockwise) -> NED (0 north, clockwise), in (-pi, pi].

    An involution: the same function converts NED -> ENU.
    """
    return wrap_pi(math.pi / 2 - yaw_enu)


yaw_ned_to_enu = yaw_enu_to_ned


def euler_zyx_flu_to_frd(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """z-y-x Euler angles (rad) of an ENU/FLU attitude as the NED/FRD angles of the same attitude.

    An involution: the same function converts NED/FRD angles to ENU/FLU ones.
    """
    return roll, -pitch, yaw_enu_to_ned(yaw)


euler_zyx_frd_to_flu = euler_zyx_flu_to_frd
