"""Heading of a multicopter in Mission and Return mode, as PX4's FlightTaskAuto sets it.

An item's own yaw (MISSION_ITEM param4) wins; without one the heading comes from
MPC_YAW_MODE (:func:`heading_from_mode`). The setpoint then turns toward that heading at
no more than MPC_YAWRAUTO_MAX (PX4's ``_limitYawRate``), so a 90 deg corner takes 2 s at
the default 45 deg/s. Pure, sim time; all headings in ENU radians (0 = east, CCW).
"""

from __future__ import annotations

import math

import numpy as np

from bridge.geometry import heading_of_vector, wrap_pi

TOWARDS_WAYPOINT, TOWARDS_HOME, AWAY_FROM_HOME, ALONG_TRAJECTORY, YAW_FIRST, YAW_FIXED = range(6)
ALONG_TRAJECTORY_MIN_SPEED_MPS = 0.5  # MPC_YAW_MODE 3: slower than this, the heading is kept
MAX_STEP_S = 0.1  # a longer gap between updates (mode re-entered) turns at most this far


def heading_vector(mode: int, here_m: np.ndarray, target_m: np.ndarray, velocity_mps: np.ndarray,
                   home_m: np.ndarray) -> np.ndarray | None:
    """The horizontal vector the nose should point along under MPC_YAW_MODE ``mode``.

    Parameters
    ----------
    mode : int
        MPC_YAW_MODE: 0 towards the waypoint, 1 towards home, 2 away from home, 3 along the
        trajectory (the ground velocity), 4 towards the waypoint (yaw first, then go),
        5 yaw fixed.
    here_m, target_m, home_m : ndarray
        Vehicle, current target and home positions, m, ENU, shape (3,).
    velocity_mps : ndarray
        Vehicle velocity, m/s, ENU, shape (3,).

    Returns
    -------
    ndarray or None
        Shape (2,); None when the mode gives no heading (fixed, or too slow along a trajectory).
    """
    if mode in (TOWARDS_WAYPOINT, YAW_FIRST):
        return np.asarray(target_m[:2] - here_m[:2], dtype=float)
    if mode == TOWARDS_HOME:
        return np.asarray(home_m[:2] - here_m[:2], dtype=float)
    if mode == AWAY_FROM_HOME:
        return np.asarray(here_m[:2] - home_m[:2], dtype=float)
    if mode == ALONG_TRAJECTORY and math.hypot(*velocity_mps[:2]) > ALONG_TRAJECTORY_MIN_SPEED_MPS:
        return np.asarray(velocity_mps[:2], dtype=float)
    return None


class AutoYaw:
    """Rate-limited heading setpoint of the auto modes (PX4 FlightTaskAuto).

    As PX4's ``_set_heading_from_mode``, the heading toward a point is computed only while
    the vehicle is outside the target's acceptance radius; once inside, it locks until the
    next target (:meth:`new_target`), so the vehicle does not spin over a waypoint.

    Attributes
    ----------
    setpoint : float
        Heading setpoint, rad, ENU.
    aligned : bool
        The setpoint has reached the desired heading (PX4 ``_yaw_sp_aligned``; MPC_YAW_MODE 4
        waits for it before moving on).
    """

    def __init__(self) -> None:
        self.setpoint = 0.0
        self.aligned = True
        self._locked = False
        self._t_us: int | None = None

    def reset(self, yaw_rad: float) -> None:
        """Start from the vehicle's heading (entering Mission or Return)."""
        self.setpoint, self.aligned, self._locked, self._t_us = yaw_rad, True, False, None

    def new_target(self) -> None:
        """A new target: compute the heading toward it again."""
        self._locked = False

    def update(self, t_us: int, desired_rad: float, vector_xy: np.ndarray | None,
               acceptance_m: float, rate_max_radps: float) -> float:
        """Advance the setpoint to ``t_us``; the heading to fly.

        Parameters
        ----------
        desired_rad : float
            The item's own heading, rad ENU, or NaN to take it from ``vector_xy``.
        vector_xy : ndarray or None
            :func:`heading_vector`'s answer (None: keep the setpoint).
        acceptance_m : float
            Inside this distance (``|vector_xy|``) the heading locks.
        rate_max_radps : float
            MPC_YAWRAUTO_MAX, rad/s.
        """
        dt = 0.0 if self._t_us is None else min(max(t_us - self._t_us, 0) * 1e-6, MAX_STEP_S)
        self._t_us = t_us
        if not math.isfinite(desired_rad) and vector_xy is not None and not self._locked:
            if math.hypot(*vector_xy) < acceptance_m:
                self._locked = True
            else:
                desired_rad = heading_of_vector(vector_xy)
        if not math.isfinite(desired_rad):
            self.aligned = True
            return self.setpoint
        error = wrap_pi(desired_rad - self.setpoint)
        step = rate_max_radps * dt
        self.aligned = abs(error) <= step
        self.setpoint = wrap_pi(self.setpoint + float(np.clip(error, -step, step)))
        return self.setpoint
