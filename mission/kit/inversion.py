"""Dynamic inversion of the quadrotor's translational dynamics, (2.46)-(2.50).

The outer loop of Fig. 2.12(b) asks for an acceleration a_q; the vehicle takes roll,
pitch and collective thrust. With the force

    f = m_q a_q + m_q g e3 + T mu                                        (2.46), (2.49)

expressed in the heading frame R_z(psi)^T (so the result holds for any measured yaw; the
text has psi = 0), (2.50) gives theta = asin(f_x / F), phi = -atan2(f_y, f_z) and
F = |f|. :class:`InversionLimits` are the safety limits applied to f before (2.50): a
floor on f_z that keeps the thrust axis up and a largest tilt. They are not gains: a
mission's own gains (the PD law (2.51), a hold, a search controller) produce a_q, this
module only inverts it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class InversionLimits:
    """Limits on the force of (2.46) before it is inverted.

    Attributes
    ----------
    max_tilt : float
        Largest commanded tilt of z_B from z_W, rad.
    min_vertical_force : float
        Floor on f_z as a fraction of m_q g.
    """

    max_tilt: float = 0.5
    min_vertical_force: float = 0.2


def invert_dynamics(
    a_q: ArrayLike, tension_force: ArrayLike, quad_mass: float, yaw: float = 0.0, gravity: float = 9.81,
    limits: InversionLimits | None = None,
) -> tuple[float, float, float]:
    """Roll, pitch and thrust that realise a_q under (2.46), (2.49)-(2.50).

    Parameters
    ----------
    a_q : array_like
        Desired acceleration, m/s^2, ENU, shape (3,).
    tension_force : array_like
        T mu, the cable's pull on the quadrotor, N, shape (3,) (zeros without a load).
    quad_mass : float
        m_q, kg.
    yaw : float
        Measured heading psi, rad.
    gravity : float
        g, m/s^2.
    limits : InversionLimits, optional
        Without it the force is inverted as it is.

    Returns
    -------
    tuple of float
        (phi, theta, F) in rad, rad, N.
    """
    f = quad_mass * (np.asarray(a_q, dtype=float) + gravity * E3) + np.asarray(tension_force, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    f0, f1, f2 = f
    fx, fy, fz = c * f0 + s * f1, -s * f0 + c * f1, f2
    if limits is not None:
        fz = max(fz, limits.min_vertical_force * quad_mass * gravity)
        horizontal = math.hypot(fx, fy)
        limit = fz * math.tan(limits.max_tilt)
        if horizontal > limit:
            fx, fy = fx * limit / horizontal, fy * limit / horizontal
    thrust = math.sqrt(fx**2 + fy**2 + fz**2)
    pitch = math.asin(fx / thrust)
    roll = -math.atan2(fy, fz)
    return roll, pitch, thrust
