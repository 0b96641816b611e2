"""The one place where world ENU <-> NED and body FLU <-> FRD conversions happen.

skyground's world frame is ENU with z up, as in the dissertation (the motion-capture
frame of Section 2.6 and the planar frames of (3.3)); bodies use FLU (x forward, y left,
z up). MAVLink, PX4 and every ground tool use world NED (x north, y east, z down) and
body FRD (x forward, y right, z down).

Conventions
-----------
- Quaternions are arrays ``(w, x, y, z)``, Hamilton product, and rotate a body vector into
  the world: ``v_world = q * v_body * q^-1`` (``q_enu_flu`` maps FLU to ENU).
- Rotation matrices follow the same direction: ``v_world = R @ v_body``.
- Euler angles are the aerospace z-y-x sequence: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
  In ENU/FLU, yaw 0 faces east and grows counter-clockwise seen from above; positive pitch
  tips the nose down (thrust tilts forward). In NED/FRD, yaw 0 faces north and grows
  clockwise; positive pitch raises the nose. Hence ``roll_frd = roll_flu``,
  ``pitch_frd = -pitch_flu`` and ``yaw_ned = pi/2 - yaw_enu``.

Both permutations are proper rotations by pi: ENU->NED about (1, 1, 0)/sqrt(2), FLU->FRD
about the x axis; each is its own inverse, so one function serves both directions.
"""

from __future__ import annotations

import math

import numpy as np

_SQRT_HALF = math.sqrt(0.5)
# Rotation taking ENU components to NED components (and back): swap x/y, negate z.
T_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# Rotation taking FLU components to FRD components (and back): negate y and z.
T_FLU_FRD = np.diag([1.0, -1.0, -1.0])
_Q_ENU_NED = (0.0, _SQRT_HALF, _SQRT_HALF, 0.0)
_Q_FLU_FRD = (0.0, 1.0, 0.0, 0.0)


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """World vector (position m, velocity m/s, acceleration m/s^2), ENU -> NED, shape (3,)."""
    v = np.asarray(v, dtype=float)
    return np.array([v[1], v[0], -v[2]])


ned_to_enu = enu_to_ned  # the permutation is an involution


def flu_to_frd(v: np.ndarray) -> np.ndarray:
    """Body vector (angular rate rad/s, specific force m/s^2, ...), FLU -> FRD, shape (3,)."""
    v = np.asarray(v, dtype=float)
    return np.array([v[0], -v[1], -v[2]])


frd_to_flu = flu_to_frd  # the permutation is an involution


def _qmul(a, b) -> tuple[float, float, float, float]:
    aw, ax, ay, az = map(float, a)
    bw, bx, by, bz = map(float, b)
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _qnorm(q) -> tuple[float, float, float, float]:
    w, x, y, z = map(float, q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return w / n, x / n, y / n, z / n


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions ``(w, x, y, z)``, shape (4,)."""
    return np.array(_qmul(a, b))


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with non-negative w (the two signs are one rotation)."""
    return np.array(_qnorm(q))


def rotmat_rows(q) -> tuple[tuple[float, float, float], ...]:
    """The rows of :func:`quat_to_rotmat` as tuples of floats."""
    w, x, y, z = _qnorm(q)
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def quat_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of unit quaternion ``(w, x, y, z)``: ``v_world = R @ v_body``."""
    return np.array(rotmat_rows(q))


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion of z-y-x Euler angles (rad), ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(_qnorm((
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )))


def euler_from_quat(q: np.ndarray) -> tuple[float, float, float]:
    """z-y-x Euler angles ``(roll, pitch, yaw)`` in rad of a quaternion; yaw in (-pi, pi]."""
    w, x, y, z = _qnorm(q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_from_euler_zxy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion of the dissertation's z-x-y sequence (2.48): ``R = Rz(yaw) Rx(roll) Ry(pitch)``.

    This is the roll/pitch convention of the AscTec FCU inputs (Section 2.6.1) and of
    :class:`vehicles.mav.types.VehicleCommand`.
    """
    qz = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    qx = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
    qy = (math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0)
    return np.array(_qnorm(_qmul(_qmul(qz, qx), qy)))


def euler_zxy_from_quat(q: np.ndarray) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` of the z-x-y sequence (2.48); roll in [-pi/2, pi/2].

    From (2.48): R[2, 1] = sin(roll), R[2, 0] = -cos(roll) sin(pitch),
    R[2, 2] = cos(roll) cos(pitch), R[0, 1] = -cos(roll) sin(yaw), R[1, 1] = cos(roll) cos(yaw).
    """
    r = rotmat_rows(q)
    roll = math.asin(max(-1.0, min(1.0, r[2][1])))
    pitch = math.atan2(-r[2][0], r[2][2])
    yaw = math.atan2(-r[0][1], r[1][1])
    return roll, pitch, yaw


def quat_enu_flu_to_ned_frd(q_enu_flu: np.ndarray) -> np.ndarray:
    """Attitude FLU->ENU to attitude FRD->NED: ``q_ned_frd = q_ned_enu * q * q_flu_frd``."""
    return np.array(_qnorm(_qmul(_qmul(_Q_ENU_NED, q_enu_flu), _Q_FLU_FRD)))


quat_ned_frd_to_enu_flu = quat_enu_flu_to_ned_frd  # both factors are involutions


def rotmat_enu_flu_to_ned_frd(r_enu_flu: np.ndarray) -> np.ndarray:
    """Rotation matrix FLU->ENU (3, 3) to FRD->NED (3, 3)."""
    return T_ENU_NED @ np.asarray(r_enu_flu, dtype=float) @ T_FLU_FRD


rotmat_ned_frd_to_enu_flu = rotmat_enu_flu_to_ned_frd


def yaw_enu_to_ned(yaw_enu: float) -> float:
    """Heading, rad: ENU (0 east, counter-clockwise) -> NED (0 north, clockwise), (-pi, pi]."""
    return wrap_pi(math.pi / 2 - yaw_enu)


yaw_ned_to_enu = yaw_enu_to_ned


def euler_flu_to_frd(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """Euler angles of an ENU/FLU attitude expressed as NED/FRD Euler angles (rad)."""
    return roll, -pitch, yaw_enu_to_ned(yaw)


euler_frd_to_flu = euler_flu_to_frd


def wrap_pi(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
