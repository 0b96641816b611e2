"""A rover carried as a quadrotor's cable-suspended load, until it is set down free.

The quadrotor participant simulates the load (vehicles.load): a rover named as its
``load.body`` is that point load, and the rover participant, told ``carried_by`` the
quadrotor, does not integrate its unicycle (3.3) while carried. It takes its pose from
the load's state in the quadrotor's ``state/<quad>`` (``load_position``,
``load_velocity``, ``load_mode``), published at step k and read at step k + 1: the rover's
pose lags the load by one bus step, as every bus reading does (lockstep contract).

* Position: the load's centre less half the rover's height (the platform origin sits on
  the ground when the load rests there, ``params/octoroach.toml`` height / 2 = the load's
  radius).
* Heading: a point load has none; the rover keeps the heading it had when it was picked
  up, through the flight and after it is set down.
* Free: once the load is Detached (the hook released it, MAV_CMD_DO_GRIPPER) and at rest
  on the ground; from then on it is a normal rover at that point. Until then arming is
  refused with the reason (:meth:`Carriage.arming_refusal`) and no setpoint moves it.

The same carriage serves a rover hooked at run time (vehicles.hook): its pose then comes
from the quadrotor's ``hook/<quad>`` report (bridge.schemas.hook.HookReport, the same
``load_*`` fields), and it starts at the step that report first names the rover.
"""

from __future__ import annotations

import numpy as np

from bridge.schemas.hook import HookReport
from bridge.schemas.state import BodyState

DETACHED = -1  # vehicles.load.LoadMode.DETACHED, as the state schema carries it
START_TOLERANCE_M = 0.01  # the load's start and the rover's start must agree to this, m


class Carriage:
    """The carried state of one rover.

    Parameters
    ----------
    carrier : str
        The quadrotor body whose load the rover is.
    half_height_m : float
        Half the rover's height, m: the load centre's height above the rover's origin.
    start_m : ndarray
        The rover's own start position, m, ENU, shape (3,): where the load must start.

    Attributes
    ----------
    free : bool
        Released and at rest: the rover drives again.
    free_t_us : int or None
        Sim time of the bus step the rover became free, us.
    """

    def __init__(self, carrier: str, half_height_m: float, start_m: np.ndarray) -> None:
        self.carrier = carrier
        self.half_height_m = half_height_m
        self.start_m = np.asarray(start_m, dtype=float)
        self.free = False
        self.free_t_us: int | None = None
        self._checked = False

    def pose(self, body: BodyState | HookReport | None, t_us: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The rover's position and velocity (m, m/s, ENU, (3,)) from the carrier's newest
        state, or None when there is none yet; marks the rover free when it is set down.

        Raises
        ------
        ValueError
            The carrier has no load, or its load started elsewhere than the rover.
        """
        if body is None:
            return None
        if body.load_position is None:
            raise ValueError(f"carried_by {self.carrier!r}: that vehicle carries no load")
        position = np.asarray(body.load_position, dtype=float) - [0.0, 0.0, self.half_height_m]
        if not self._checked:
            self._checked = True
            apart = float(np.linalg.norm(position[:2] - self.start_m[:2]))
            if apart > START_TOLERANCE_M:
                raise ValueError(f"carried_by {self.carrier!r}: its load starts {apart:.3g} m from "
                                 f"this rover; give load.position the rover's position")
        velocity = np.asarray(body.load_velocity, dtype=float)
        if body.load_mode == DETACHED and not velocity.any():
            self.free, self.free_t_us = True, int(t_us)
        return position, velocity

    def arming_refusal(self) -> str | None:
        """Why the rover may not arm (commander arming check), or None once it is free."""
        if self.free:
            return None
        return f"carried by {self.carrier}: not released and at rest on the ground"
