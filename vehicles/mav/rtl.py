"""Return mode of a multicopter as PX4 flies it (RTL_TYPE 0; pure, sim time).

On activation the destination is the horizontally closest of home and the rally points,
with its own altitude (a rally point's z; home is z = 0). The return altitude follows
PX4's cone over the destination (:func:`return_altitude`): RTL_RETURN_ALT above the
destination, capped within RTL_MIN_DIST by the cone of half-angle RTL_CONE_ANG, never
below twice NAV_ACC_RAD outside the acceptance radius, never below where the vehicle is.
Then the phases, as PX4's ``RtlDirect``:

- ``climb``: straight up to the return altitude (done within NAV_MC_ALT_RAD);
- ``return``: over the destination at that altitude (the leg profile flies it);
- ``descend``: down to RTL_DESCEND_ALT above the destination (or stay, if lower);
- ``loiter``: hold there RTL_LAND_DELAY s (0: land at once; -1: hold for ever);
- ``land``: descend at MPC_LAND_SPEED until the ground is felt; then ``landed``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from vehicles.mav.types import VehicleSnapshot

ARRIVED_M = 0.5  # over the destination within min(NAV_ACC_RAD, this) ...
ARRIVED_SPEED2_M2PS2 = 0.04  # ... and slower than 0.2 m/s: the return leg is done
CONE_LIMITS_DEG = (1.0, 89.0)  # PX4 constrains the cone half-angle to these
MOVING_PHASES = ("return",)
LANDING_PHASES = ("land", "landed")


def return_point(here_m: np.ndarray, rally_m: Sequence[np.ndarray]) -> np.ndarray:
    """Where Return lands (PX4 RTL_TYPE 0): the horizontally closest of home and the rally
    points, m, ENU, shape (3,) (a rally point keeps its altitude; home is the origin)."""
    best = np.zeros(3)
    for point in rally_m:
        if math.dist(point[:2], here_m[:2]) < math.dist(best[:2], here_m[:2]):
            best = np.asarray(point, dtype=float)
    return best


def return_destination(here_m: np.ndarray, rally_m: Sequence[np.ndarray]) -> np.ndarray:
    """x and y of :func:`return_point`, m, ENU, shape (2,)."""
    return return_point(here_m, rally_m)[:2]


def return_altitude(here_m: np.ndarray, destination_m: np.ndarray,
                    param: Callable[[str, float], float]) -> float:
    """The altitude Return flies home at, m, ENU z (PX4 ``calculate_return_alt_from_cone_half_angle``).

    Parameters
    ----------
    here_m, destination_m : ndarray
        Vehicle and destination, m, ENU, shape (3,).
    param : callable
        ``param(name, default)``: RTL_RETURN_ALT, RTL_CONE_ANG, RTL_MIN_DIST, NAV_ACC_RAD.
    """
    distance = math.dist(here_m[:2], destination_m[:2])
    floor = float(destination_m[2])
    acceptance = param("NAV_ACC_RAD", 2.0)
    altitude = floor + param("RTL_RETURN_ALT", 60.0)
    if distance <= acceptance:
        altitude = floor + 2.0 * distance
    else:
        cone_deg = param("RTL_CONE_ANG", 45.0)
        if cone_deg > 0.0 and distance <= param("RTL_MIN_DIST", 10.0):
            half_angle = math.radians(float(np.clip(cone_deg, *CONE_LIMITS_DEG)))
            altitude = min(floor + distance / math.tan(half_angle), altitude)
        altitude = max(altitude, floor + 2.0 * acceptance)
    return max(altitude, float(here_m[2]))


class ReturnFlight:
    """The phases of one Return (see the module docstring).

    Parameters
    ----------
    param : callable
        ``param(name, default)`` reading the live parameter table.

    Attributes
    ----------
    phase : str
        ``climb``, ``return``, ``descend``, ``loiter``, ``land`` or ``landed``.
    target_m : ndarray
        The point the phase flies to, m, ENU, shape (3,).
    destination_m : ndarray
        Where it lands, m, ENU, shape (3,).
    altitude_m : float
        The return altitude, m, ENU z.
    """

    def __init__(self, param: Callable[[str, float], float]) -> None:
        self._param = param
        self.phase = "landed"
        self.target_m = np.zeros(3)
        self.destination_m = np.zeros(3)
        self.altitude_m = 0.0
        self._loiter_since_us: int | None = None

    def start(self, here_m: np.ndarray, rally_m: Sequence[np.ndarray]) -> None:
        """Begin a Return from ``here_m`` (m, ENU) to the closest of home and ``rally_m``."""
        self.destination_m = return_point(here_m, rally_m)
        self.altitude_m = return_altitude(here_m, self.destination_m, self._param)
        self.target_m = np.array([here_m[0], here_m[1], self.altitude_m])
        self.phase, self._loiter_since_us = "climb", None

    def advance(self, t_us: int, snapshot: VehicleSnapshot) -> bool:
        """Move on to the next phase when this one is done; True when the target moved."""
        here = snapshot.position_m
        vertical = abs(float(self.target_m[2] - here[2]))
        if self.phase == "climb" and vertical < self._param("NAV_MC_ALT_RAD", 0.8):
            self.target_m = np.array([self.destination_m[0], self.destination_m[1], self.altitude_m])
            self.phase = "return"
            return True
        if self.phase == "return":
            horizontal = math.hypot(*(self.target_m[:2] - here[:2]))
            speed2 = float(snapshot.velocity_mps[:2] @ snapshot.velocity_mps[:2])
            if horizontal < min(self._param("NAV_ACC_RAD", 2.0), ARRIVED_M) and speed2 < ARRIVED_SPEED2_M2PS2:
                descend_to = min(self.destination_m[2] + self._param("RTL_DESCEND_ALT", 30.0), self.altitude_m)
                self.target_m = np.array([self.target_m[0], self.target_m[1], min(descend_to, float(here[2]))])
                self.phase = "descend"
                return True
            return False
        if self.phase == "descend" and vertical < self._param("NAV_MC_ALT_RAD", 0.8):
            self.phase, self._loiter_since_us = "loiter", t_us
        if self.phase == "loiter":
            delay_s = self._param("RTL_LAND_DELAY", 0.0)
            if delay_s >= 0.0 and t_us - self._loiter_since_us >= delay_s * 1e6:
                self.phase = "land"
            return False
        if self.phase == "land" and snapshot.landed:
            self.phase = "landed"
        return False
