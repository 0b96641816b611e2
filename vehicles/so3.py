"""Batched SO(3) maps of the attitude integrator: hat / vee, exponential and Cayley maps.

Rotation matrices map body (x forward, y left, z up) to world (ENU), as R in (2.2)-(2.3).
All functions are pure and accept a leading batch axis N. Conversions between attitude
representations (quaternions, z-x-y Euler angles (2.48), yaw) live in
:mod:`bridge.geometry`.
"""

from __future__ import annotations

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


__all__ = ["hat", "vee", "expm_so3", "cayley_so3", "reorthonormalize"]
