"""Batched SO(3) helpers: hat / vee maps, exponential map, Euler angles, quaternions.

Rotation matrices map body (x forward, y left, z up) to world (ENU), as R in (2.2)-(2.3).
Euler angles follow the z-x-y sequence of (2.48) / Sec. 4.3.2: R = Rz(psi) Rx(phi) Ry(theta).
All functions are pure and accept a leading batch axis N.
"""

from __future__ import annotations

import math

import numpy as np


def hat(w: np.ndarray) -> np.ndarray:
    """Hat map of (2.3): vectors (N, 3) -> skew-symmetric matrices (N, 3, 3)."""
    w = np.asarray(w, dtype=float)
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def vee(m: np.ndarray) -> np.ndarray:
    """Vee map (inverse of hat, used in (2.37)): (N, 3, 3) -> (N, 3)."""
    return np.stack((m[..., 2, 1], m[..., 0, 2], m[..., 1, 0]), axis=-1)


def expm_so3(w: np.ndarray) -> np.ndarray:
    """Exponential map exp(hat(w)) by Rodrigues' formula, (N, 3) rad -> (N, 3, 3).

    Uses exp(hat w) = cos(t) I + sin(t)/t hat(w) + (1 - cos t)/t^2 w w^T with t = |w|,
    with Taylor coefficients below t = 1e-4 so the result is orthogonal to rounding.
    """
    t2 = np.einsum("...i,...i->...", w, w)
    t = np.sqrt(t2)
    small = t < 1e-4
    safe_t = np.where(small, 1.0, t)
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(safe_t) / safe_t)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(safe_t)) / (safe_t * safe_t))
    c = np.where(small, 1.0 - t2 / 2.0 + t2 * t2 / 24.0, np.cos(safe_t))
    out = b[..., None, None] * (w[..., :, None] * w[..., None, :])
    aw = a[..., None] * w
    out[..., 0, 0] += c
    out[..., 1, 1] += c
    out[..., 2, 2] += c
    out[..., 0, 1] -= aw[..., 2]
    out[..., 0, 2] += aw[..., 1]
    out[..., 1, 0] += aw[..., 2]
    out[..., 1, 2] -= aw[..., 0]
    out[..., 2, 0] -= aw[..., 1]
    out[..., 2, 1] += aw[..., 0]
    return out


def _constant(values) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.flags.writeable = False
    return out


# read-only constants: hat(v) flattened = v @ _HAT9; the identity flattened
_HAT9 = _constant(((0, 0, 0, 0, 0, -1, 0, 1, 0),
                   (0, 0, 1, 0, 0, 0, -1, 0, 0),
                   (0, -1, 0, 1, 0, 0, 0, 0, 0)))
_EYE9 = _constant((1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0))


def cayley_so3(phi: np.ndarray, exact_angle: bool = True) -> np.ndarray:
    """Cayley map (I - hat(u)/2)^-1 (I + hat(u)/2), (N, 3) rad -> (N, 3, 3).

    Exactly orthogonal (to rounding).  The plain map (u = phi) rotates by 2 atan(|phi|/2)
    = |phi| - |phi|^3 / 12 + ...; with ``exact_angle`` the argument is stretched,
    u = phi 2 tan(|phi|/2) / |phi| (series to |phi|^4, relative angle error < |phi|^6 / 2000),
    so the result is exp(hat(phi)) to rounding for the small angles of a 1 kHz substep
    (|phi| < 0.1 rad).  With v = u / 2 and k = 2 / (1 + |v|^2) it is
    (1 - k |v|^2) I + k hat(v) + k v v^T.
    """
    if exact_angle:
        p2 = np.einsum("ij,ij->i", phi, phi)
        v = (0.5 + p2 * (1.0 / 24.0 + p2 / 240.0))[:, None] * phi
    else:
        v = 0.5 * phi
    t2 = np.einsum("ij,ij->i", v, v)
    k = 2.0 / (1.0 + t2)
    kv = k[:, None] * v
    out = (kv[:, :, None] * v[:, None, :]).reshape(-1, 9)
    out += kv @ _HAT9
    out += (1.0 - k * t2)[:, None] * _EYE9
    return out.reshape(-1, 3, 3)


def reorthonormalize(r: np.ndarray) -> np.ndarray:
    """One Newton step of the polar decomposition, R (3 I - R^T R) / 2, (N, 3, 3).

    Removes first-order rounding drift from orthogonality; a no-op on an exact rotation.
    """
    rtr = np.matmul(np.swapaxes(r, -1, -2), r)
    return np.matmul(r, 1.5 * np.eye(3) - 0.5 * rtr)


def rotation_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotation matrix of (2.48), z-x-y sequence, angles in rad, shape (N,) -> (N, 3, 3)."""
    cf, sf = np.cos(roll), np.sin(roll)
    ct, st = np.cos(pitch), np.sin(pitch)
    cp, sp = np.cos(yaw), np.sin(yaw)
    out = np.empty(np.shape(roll) + (3, 3))
    out[..., 0, 0] = cp * ct - sf * sp * st
    out[..., 0, 1] = -cf * sp
    out[..., 0, 2] = cp * st + ct * sf * sp
    out[..., 1, 0] = ct * sp + cp * sf * st
    out[..., 1, 1] = cf * cp
    out[..., 1, 2] = sp * st - cp * ct * sf
    out[..., 2, 0] = -cf * st
    out[..., 2, 1] = sf
    out[..., 2, 2] = cf * ct
    return out


def euler_from_rotation(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw (rad) of (2.48) from rotation matrices (N, 3, 3).

    Returns
    -------
    roll : numpy.ndarray
        phi in [-pi/2, pi/2], shape (N,).
    pitch, yaw : numpy.ndarray
        theta, psi in (-pi, pi], shape (N,).
    """
    roll = np.arcsin(np.clip(r[..., 2, 1], -1.0, 1.0))
    pitch = np.arctan2(-r[..., 2, 0], r[..., 2, 2])
    yaw = np.arctan2(-r[..., 0, 1], r[..., 1, 1])
    return roll, pitch, yaw


def quaternion_from_rotation(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of rotations (N, 3, 3) -> (N, 4).

    Same frames as R (body FLU -> world ENU); NED/FRD conversion lives in vehicles/frames.py.
    Shepperd's method: pick the largest of 4 w^2, 4 x^2, 4 y^2, 4 z^2 for accuracy.  One
    matrix at a time on floats, ~2 us each; array code with the branch selection costs ~75 us
    whatever N, so this is cheaper up to ~40 matrices, more than a participant usually flies.
    """
    r = np.asarray(r, dtype=float)
    quats = [_quaternion_one(*m) for m in r.reshape(-1, 9).tolist()]
    return np.array(quats, dtype=float).reshape(r.shape[:-2] + (4,))


def _quaternion_one(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> list[float]:
    """:func:`quaternion_from_rotation` of one matrix (Shepperd's method)."""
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
        norm = -norm                            # q and -q are one rotation: keep w >= 0
    return [c / norm for c in q]


def rotation_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) from quaternions (w, x, y, z), shape (N, 4)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def level_rotation(r: np.ndarray) -> np.ndarray:
    """Keep only the heading of R (roll = pitch = 0), (N, 3, 3): a vehicle resting flat."""
    _, _, yaw = euler_from_rotation(r)
    zeros = np.zeros_like(yaw)
    return rotation_from_euler(zeros, zeros, yaw)
