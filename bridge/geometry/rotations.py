"""Attitude representations and the conversions between them, for one body or a batch.

A rotation maps a body vector to the world, ``v_world = R @ v_body``: the columns of R are
the body axes in world coordinates, (2.2), and R evolves by (2.3), dR/dt = R hat(Omega).
Quaternions are ``(w, x, y, z)`` (Hamilton product), rotating the same way:
``v_world = q * v_body * q^-1``; a quaternion and its negative are one rotation, and every
quaternion returned here has w >= 0. Two Euler sequences are in use:

- **z-x-y**, ``R = Rz(yaw) Rx(roll) Ry(pitch)``, (2.48) and Sec. 4.3.2: the dissertation's
  own angles, the AscTec FCU's roll/pitch inputs (Sec. 2.6.1), the quadrotor physics.
- **z-y-x** (aerospace), ``R = Rz(yaw) Ry(pitch) Rx(roll)``: MAVLink's ATTITUDE angles.

Which frames R connects is the caller's (ENU/FLU inside skyground, NED/FRD on MAVLink,
:mod:`bridge.geometry.frames`). Quaternions have shape ``(..., 4)``, rotation matrices
``(..., 3, 3)`` and angles ``(...)``, rad; a single body is the empty batch shape, and its
arithmetic runs on Python floats (the per-step MAVLink paths convert one attitude at a
time, where numpy's per-call overhead would cost more than the formula). Floats and arrays
go through one formula, so one body and the same body inside a batch give the same bits.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np


class _Ops(NamedTuple):
    """The elementary functions a formula needs, for Python floats or for numpy arrays."""

    sin: Callable
    cos: Callable
    asin: Callable
    atan2: Callable
    sqrt: Callable
    clip_unit: Callable


_FLOAT_OPS = _Ops(math.sin, math.cos, math.asin, math.atan2, math.sqrt,
                  lambda v: max(-1.0, min(1.0, v)))
_ARRAY_OPS = _Ops(np.sin, np.cos, np.arcsin, np.arctan2, np.sqrt,
                  lambda v: np.minimum(np.maximum(v, -1.0), 1.0))


def _ops(value) -> _Ops:
    return _FLOAT_OPS if isinstance(value, float) else _ARRAY_OPS


def _scalars(values) -> list:
    """Angles as floats when all are scalars (one body), else as float arrays (a batch)."""
    if all(isinstance(v, (float, int)) for v in values):
        return [float(v) for v in values]
    arrays = [v if isinstance(v, np.ndarray) else np.asarray(v, dtype=float) for v in values]
    if all(a.ndim == 0 for a in arrays):
        return [float(a) for a in arrays]
    return arrays


def _components(q: np.ndarray) -> tuple:
    """``(w, x, y, z)``: floats for shape (4,), arrays of the batch shape otherwise."""
    if q.shape[-1:] != (4,):
        raise ValueError(f"a quaternion has 4 components (w, x, y, z), got shape {q.shape}")
    if q.ndim == 1:
        return tuple(q.tolist())
    return tuple(np.moveaxis(q, -1, 0))


def _pack(parts: tuple, tail: tuple[int, ...]) -> np.ndarray:
    """Stack per-element results (floats or equal-shape arrays) to shape ``batch + tail``."""
    if all(isinstance(p, float) for p in parts):
        out = np.array(parts, dtype=float)
        return out if len(tail) == 1 else out.reshape(tail)
    shapes = {getattr(p, "shape", ()) for p in parts}
    if len(shapes) == 1:
        stacked = np.array(parts, dtype=float)  # (len(parts), *batch)
        last = stacked.transpose(tuple(range(1, stacked.ndim)) + (0,))
        return np.ascontiguousarray(last.reshape(stacked.shape[1:] + tail))
    shape = np.broadcast_shapes(*shapes)
    out = np.empty(shape + (len(parts),))
    for i, part in enumerate(parts):
        out[..., i] = part
    return out.reshape(shape + tail)


def _unit(w, x, y, z) -> tuple:
    """Components divided by the norm, sign chosen so that w >= 0 (floats or arrays)."""
    if isinstance(w, float):
        n = math.sqrt(w * w + x * x + y * y + z * z)
        n = -n if w < 0.0 else n
    else:
        n = np.sqrt(w * w + x * x + y * y + z * z)
        n = np.where(w < 0.0, -n, n)
    return w / n, x / n, y / n, z / n


def _product(a: tuple, b: tuple) -> tuple:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply b, then a), shapes (..., 4) broadcast -> (..., 4)."""
    return _pack(_product(_components(np.asarray(a, float)), _components(np.asarray(b, float))),
                 (4,))


def quaternion_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions with w >= 0 (q and -q are one rotation), (..., 4) -> (..., 4)."""
    return _pack(_unit(*_components(np.asarray(q, float))), (4,))


def _rotation_entries(q: np.ndarray) -> tuple:
    """The nine entries of R(q), row-major, floats for one quaternion or batch arrays."""
    w, x, y, z = _unit(*_components(np.asarray(q, float)))
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def rotation_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions (normalised first), (..., 4) -> (..., 3, 3)."""
    return _pack(_rotation_entries(q), (3, 3))


def quaternion_from_rotation(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (w >= 0) of rotation matrices, (..., 3, 3) -> (..., 4).

    Shepperd's method: the largest of 4 w^2, 4 x^2, 4 y^2, 4 z^2 picks the formula, for
    accuracy near every rotation. One matrix at a time on floats (~2 us each); the array
    form with the branch selection costs ~75 us whatever N, so this is cheaper up to ~40
    matrices, more than one participant flies.
    """
    r = np.asarray(r, dtype=float)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"a rotation matrix has shape (3, 3), got {r.shape}")
    quats = [_shepperd(*m) for m in r.reshape(-1, 9).tolist()]
    return np.array(quats, dtype=float).reshape(r.shape[:-2] + (4,))


def _shepperd(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> tuple:
    tr = r00 + r11 + r22
    diag = (tr, 2 * r00 - tr, 2 * r11 - tr, 2 * r22 - tr)
    k = diag.index(max(diag))
    if k == 0:
        q = (1 + tr, r21 - r12, r02 - r20, r10 - r01)
    elif k == 1:
        q = (r21 - r12, 1 + 2 * r00 - tr, r01 + r10, r02 + r20)
    elif k == 2:
        q = (r02 - r20, r01 + r10, 1 + 2 * r11 - tr, r12 + r21)
    else:
        q = (r10 - r01, r02 + r20, r12 + r21, 1 + 2 * r22 - tr)
    norm = math.sqrt(sum(c * c for c in q))
    if q[0] < 0.0:
        norm = -norm
    return tuple(c / norm for c in q)


def rotation_from_euler_zxy(roll, pitch, yaw) -> np.ndarray:
    """R = Rz(yaw) Rx(roll) Ry(pitch) of (2.48), angles rad, shape (...) -> (..., 3, 3)."""
    roll, pitch, yaw = _scalars((roll, pitch, yaw))
    ops = _ops(roll)
    cf, sf = ops.cos(roll), ops.sin(roll)
    ct, st = ops.cos(pitch), ops.sin(pitch)
    cp, sp = ops.cos(yaw), ops.sin(yaw)
    return _pack((cp * ct - sf * sp * st, -cf * sp, cp * st + ct * sf * sp,
                  ct * sp + cp * sf * st, cf * cp, sp * st - cp * ct * sf,
                  -cf * st, sf, cf * ct), (3, 3))


def euler_zxy_from_rotation(r: np.ndarray) -> tuple:
    """``(roll, pitch, yaw)`` of (2.48) from rotations (..., 3, 3), rad, each shape (...).

    From (2.48): R[2, 1] = sin(roll), R[2, 0] = -cos(roll) sin(pitch),
    R[2, 2] = cos(roll) cos(pitch), R[0, 1] = -cos(roll) sin(yaw), R[1, 1] = cos(roll) cos(yaw).
    Roll is in [-pi/2, pi/2], pitch and yaw in (-pi, pi]; floats for one matrix.
    """
    r = np.asarray(r, dtype=float)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"a rotation matrix has shape (3, 3), got {r.shape}")
    if r.ndim == 2:
        return _euler_zxy(*r.ravel().tolist())
    return _euler_zxy(None, r[..., 0, 1], None, None, r[..., 1, 1], None,
                      r[..., 2, 0], r[..., 2, 1], r[..., 2, 2])


def _euler_zxy(_r00, r01, _r02, _r10, r11, _r12, r20, r21, r22) -> tuple:
    """(2.48)'s angles from the entries of R, row-major (floats or arrays)."""
    ops = _ops(r01)
    return ops.asin(ops.clip_unit(r21)), ops.atan2(-r20, r22), ops.atan2(-r01, r11)


def quaternion_from_euler_zxy(roll, pitch, yaw) -> np.ndarray:
    """Quaternions of the z-x-y sequence (2.48), ``qz(yaw) qx(roll) qy(pitch)``, rad.

    Angles of shape (...) (broadcast) -> (..., 4).
    """
    half = [a * 0.5 for a in _scalars((roll, pitch, yaw))]
    ops = _ops(half[0])
    (cf, sf), (ct, st), (cp, sp) = ((ops.cos(h), ops.sin(h)) for h in half)
    q = _product(_product((cp, 0.0, 0.0, sp), (cf, sf, 0.0, 0.0)), (ct, 0.0, st, 0.0))
    return _pack(_unit(*q), (4,))


def euler_zxy_from_quaternion(q: np.ndarray) -> tuple:
    """``(roll, pitch, yaw)`` of (2.48) of quaternions (..., 4), rad; roll in [-pi/2, pi/2]."""
    return _euler_zxy(*_rotation_entries(q))


def quaternion_from_euler_zyx(roll, pitch, yaw) -> np.ndarray:
    """Quaternions of aerospace z-y-x angles, ``R = Rz(yaw) Ry(pitch) Rx(roll)``, rad.

    Angles of shape (...) (broadcast) -> (..., 4).
    """
    half = [a * 0.5 for a in _scalars((roll, pitch, yaw))]
    ops = _ops(half[0])
    (cr, sr), (cp, sp), (cy, sy) = ((ops.cos(h), ops.sin(h)) for h in half)
    return _pack(_unit(cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                       cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy), (4,))


def euler_zyx_from_quaternion(q: np.ndarray) -> tuple:
    """Aerospace z-y-x ``(roll, pitch, yaw)`` of quaternions (..., 4), rad; yaw in (-pi, pi].

    Floats for one quaternion, arrays of the batch shape otherwise.
    """
    w, x, y, z = _unit(*_components(np.asarray(q, float)))
    ops = _ops(w)
    return (ops.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            ops.asin(ops.clip_unit(2 * (w * y - z * x))),
            ops.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def heading_from_quaternion(q):
    """Heading of the body x axis projected on the ground, rad, in (-pi, pi], (..., 4) -> (...).

    The z-y-x yaw of :func:`euler_zyx_from_quaternion`, which is the heading (ENU: 0 east,
    counter-clockwise) of R's first column, ``atan2(R[1, 0], R[0, 0])``, for every attitude
    that is not pointing the nose straight up or down. For a level body (a rover, a
    vehicle at rest) it is also the yaw psi of (2.48).
    """
    return euler_zyx_from_quaternion(q)[2]


def rotation_from_yaw(yaw) -> np.ndarray:
    """A level body's attitude (roll = pitch = 0), Rz(yaw), yaw rad, (...) -> (..., 3, 3)."""
    zeros = np.zeros_like(yaw, dtype=float)
    return rotation_from_euler_zxy(zeros, zeros, yaw)


def level_rotation(r: np.ndarray) -> np.ndarray:
    """Keep only the (2.48) heading of R: a vehicle resting flat, (..., 3, 3) -> (..., 3, 3)."""
    return rotation_from_yaw(euler_zxy_from_rotation(r)[2])
