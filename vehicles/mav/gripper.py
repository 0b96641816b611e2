"""A vehicle's payload gripper (cargo hook): MAV_CMD_DO_GRIPPER decided, pure state.

A flight stack takes the release of its cargo as COMMAND_LONG MAV_CMD_DO_GRIPPER with
param1 the gripper instance and param2 GRIPPER_ACTION_RELEASE (0) or GRIPPER_ACTION_GRAB
(1), answers COMMAND_ACK and says what it did in a STATUSTEXT (PX4's payload deliverer,
ArduPilot's gripper library). Here the hook holds the cable of the vehicle's
cable-suspended load (vehicles.load): releasing opens it, the vehicle participant then
detaches the load (:func:`vehicles.load.release`).

Two kinds of hook:

* a hook that starts with its load (the quadrotor's ``load`` table) cannot catch another:
  GRAB is accepted while it is closed (nothing changes) and denied once it opened;
* a hook fitted empty (the quadrotor's ``hook`` table, vehicles.hook) is given a
  ``reach`` callback: GRAB asks it which body lies within reach, holds that body
  ("Gripper grabbed <body>") or is denied with the callback's reason ("Gripper: nothing
  in reach, rover1 0.3 m aside": one STATUSTEXT of at most 50 characters); the vehicle
  participant then attaches the body as the load (:func:`vehicles.load.attach`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
RELEASE = mavlink.GRIPPER_ACTION_RELEASE
GRAB = mavlink.GRIPPER_ACTION_GRAB
INSTANCE = 1
"""The one gripper of a vehicle; param1 = 0 also names it (PX4 ignores the instance)."""

Reach = Callable[[int], "tuple[str | None, str]"]
"""``reach(t_us) -> (body, why)``: the body within the hook's reach, or None and why none is."""


class Gripper:
    """The cargo hook of one vehicle.

    Parameters
    ----------
    fitted : bool
        Whether the vehicle has a hook.
    reach : callable, optional
        For a hook fitted empty: ``reach(t_us) -> (body, why)``, what a GRAB would catch.
        Without it the hook starts holding the vehicle's load and cannot catch another.

    Attributes
    ----------
    holding : bool
        Whether the hook is closed on a load.
    body : str or None
        The body a grab caught (None for a load the vehicle started with, or before a grab).
    released_us, grabbed_us : int or None
        Sim time the hook last opened / last caught a body, us.
    """

    def __init__(self, fitted: bool = False, reach: Reach | None = None) -> None:
        self.fitted = fitted
        self.reach = reach
        self.holding = fitted and reach is None
        self.body: str | None = None
        self.released_us: int | None = None
        self.grabbed_us: int | None = None

    def fit_empty(self, reach: Reach) -> None:
        """Make this an empty hook that catches what ``reach`` finds (before the first step)."""
        self.reach, self.holding = reach, False

    @property
    def released(self) -> bool:
        """Whether the hook opened since it last held a load (the load is free)."""
        return not self.holding and self.released_us is not None

    def actuate(self, t_us: int, instance: float, action: float) -> tuple[int, str | None]:
        """MAV_CMD_DO_GRIPPER: the MAV_RESULT and the STATUSTEXT to send (or None)."""
        if not self.fitted:
            return UNSUPPORTED, "Gripper: none fitted"
        if not (math.isfinite(instance) and instance in (0.0, float(INSTANCE))):
            return DENIED, f"Gripper: no instance {instance:g} (this vehicle has gripper {INSTANCE})"
        if action == RELEASE:
            if not self.holding:
                return ACCEPTED, None
            self.holding, self.released_us = False, int(t_us)
            return ACCEPTED, "Gripper released"
        if action == GRAB:
            if self.holding:
                return ACCEPTED, None
            if self.reach is None:
                return DENIED, "Gripper: grabbing a released load is not modelled"
            body, why = self.reach(int(t_us))
            if body is None:
                return DENIED, f"Gripper: nothing in reach, {why}"
            self.holding, self.body, self.grabbed_us = True, body, int(t_us)
            return ACCEPTED, f"Gripper grabbed {body}"
        return DENIED, f"Gripper: action {action:g} is neither release (0) nor grab (1)"
