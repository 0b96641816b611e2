"""Altitude and horizontal position holds: the pseudo-control of (2.51) for one vehicle.

Both produce an acceleration for the dynamic inversion (:mod:`mission.kit.inversion`):

* :class:`AltitudeHold`: a_z = a_ref + k_v (v_ref - v_z) + k_p (z_ref - z) + k_i I, the z
  row of (2.51) with integral action; I integrates z_ref - z only once the vehicle is
  ``airborne_m`` above the ground it stood on (no windup on the pad) and is clamped to
  ``integral_bound`` (anti-windup);
* :func:`position_hold`: a_xy = k_p (r_ref - r) - k_v v, the x-y rows of (2.51) for a
  reference at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class AltitudeGains:
    """Gains of :class:`AltitudeHold`.

    Attributes
    ----------
    k_p, k_v, k_i : float
        1/s^2, 1/s, 1/s^3.
    integral_bound : float
        Largest |I|, m s.
    airborne_m : float
        Height above the ground the vehicle stood on from which I integrates, m.
    """

    k_p: float = 9.0
    k_v: float = 6.0
    k_i: float = 4.0
    integral_bound: float = 1.0
    airborne_m: float = 0.02


class AltitudeHold:
    """The z row of (2.51) with a clamped integral (module docstring).

    Parameters
    ----------
    gains : AltitudeGains
    step_s : float
        Sample time of the integral, s.
    ground_z : float
        Height the vehicle stood on, m.
    """

    def __init__(self, gains: AltitudeGains, step_s: float, ground_z: float) -> None:
        self.gains, self.step_s, self.ground_z = gains, step_s, ground_z
        self.integral = 0.0

    def __call__(self, z_ref: float, vz_ref: float, az_ref: float, z: float, vz: float) -> float:
        """The vertical acceleration to command, m/s^2, for the reference and the measurement."""
        g = self.gains
        error = z_ref - z
        if z > self.ground_z + g.airborne_m:
            self.integral = min(max(self.integral + error * self.step_s, -g.integral_bound), g.integral_bound)
        return az_ref + g.k_v * (vz_ref - vz) + g.k_p * error + g.k_i * self.integral


def position_hold(target: ArrayLike, position: ArrayLike, velocity: ArrayLike, k_p: float,
                  k_v: float) -> NDArray[np.float64]:
    """a = k_p (target - position) - k_v velocity, m/s^2 (any dimension: arrays of one shape)."""
    return k_p * (np.asarray(target) - np.asarray(position)) - k_v * np.asarray(velocity)
