"""A smooth reference along one horizontal leg of a Mission or Return (pure, sim time).

PX4 flies a leg with a jerk-limited trajectory (FlightTaskAutoLineSmoothVel): speed up to
MPC_XY_CRUISE with acceleration MPC_ACC_HOR and jerk MPC_JERK_AUTO, brake so as to stop on
the waypoint. :class:`LegProfile` does the same in one dimension along the leg: the
reference point moves from the leg's start to its end, its speed following the braking
curve ``v = a (-tau/2 + sqrt(tau^2/4 + 2 d / a))`` (constant deceleration ``a`` after a
jerk ramp of ``tau = a / j``) for the distance ``d`` left, its acceleration rising at most
``j`` (braking follows the curve at once; its ``tau`` term is the room PX4's jerk ramp
takes). The position controller tracks the point with the profile's velocity as
feed-forward, instead of a step to the waypoint that only its speed clip limits.
"""

from __future__ import annotations

import math

import numpy as np

MAX_STEP_S = 0.1  # a longer gap between updates advances the profile at most this far
ARRIVED_M = 1e-3  # the braking curve ends in an exponential creep (time constant tau / 2): snap


def braking_speed(distance_m: float, accel_mps2: float, jerk_mps3: float) -> float:
    """Highest speed (m/s) from which a jerk-limited brake stops within ``distance_m``."""
    tau = accel_mps2 / jerk_mps3
    return accel_mps2 * (-tau / 2.0 + math.sqrt(tau * tau / 4.0 + 2.0 * max(distance_m, 0.0) / accel_mps2))


class LegProfile:
    """Reference point along a straight leg (ENU, horizontal; z is the caller's).

    Attributes
    ----------
    position_m : ndarray
        Reference point, m, ENU x and y, shape (2,).
    speed_mps : float
        Its speed along the leg, m/s.
    """

    def __init__(self) -> None:
        self._start = np.zeros(2)
        self._direction = np.zeros(2)
        self._length = 0.0
        self._s = 0.0
        self._accel = 0.0
        self.speed_mps = 0.0
        self.position_m = np.zeros(2)
        self._t_us: int | None = None

    def start(self, start_m: np.ndarray, end_m: np.ndarray, velocity_mps: np.ndarray, cruise_mps: float) -> None:
        """A new leg from ``start_m`` to ``end_m`` (x, y used), entered at ``velocity_mps``
        (its component along the leg, up to ``cruise_mps``, is the starting speed)."""
        self._start = np.asarray(start_m[:2], dtype=float)
        offset = np.asarray(end_m[:2], dtype=float) - self._start
        self._length = float(np.hypot(*offset))
        self._direction = offset / self._length if self._length > 0.0 else np.zeros(2)
        self._s, self._accel, self._t_us = 0.0, 0.0, None
        self.speed_mps = float(np.clip(np.dot(velocity_mps[:2], self._direction), 0.0, cruise_mps))
        self.position_m = self._start.copy()

    def hold(self) -> None:
        """Stay at the leg's start (MPC_YAW_MODE 4 turning first)."""
        self._s, self._accel, self.speed_mps, self._t_us = 0.0, 0.0, 0.0, None
        self.position_m = self._start.copy()

    @property
    def velocity_mps(self) -> np.ndarray:
        """Reference velocity, m/s, ENU x and y, shape (2,)."""
        return self._direction * self.speed_mps

    def step(self, t_us: int, cruise_mps: float, accel_mps2: float, jerk_mps3: float) -> None:
        """Advance to ``t_us`` (MPC_XY_CRUISE, MPC_ACC_HOR, MPC_JERK_AUTO)."""
        dt = 0.0 if self._t_us is None else min(max(t_us - self._t_us, 0) * 1e-6, MAX_STEP_S)
        self._t_us = t_us
        if dt == 0.0:
            return
        wanted = min(cruise_mps, braking_speed(self._length - self._s, accel_mps2, jerk_mps3))
        accel_wanted = float(np.clip((wanted - self.speed_mps) / dt, -accel_mps2, accel_mps2))
        if accel_wanted < self._accel:  # braking: at once, the braking curve already has the jerk ramp
            self._accel = accel_wanted
        else:
            self._accel = min(accel_wanted, self._accel + jerk_mps3 * dt)
        self.speed_mps = float(np.clip(self.speed_mps + self._accel * dt, 0.0, cruise_mps))
        self._s = min(self._s + self.speed_mps * dt, self._length)
        if self._s >= self._length - ARRIVED_M:
            self._s = self._length
            self.speed_mps, self._accel = 0.0, 0.0
        self.position_m = self._start + self._direction * self._s
