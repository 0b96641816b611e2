"""A vehicle's payload gripper (cargo hook): MAV_CMD_DO_GRIPPER decided, pure state.

A flight stack takes the release of its cargo as COMMAND_LONG MAV_CMD_DO_GRIPPER with
param1 the gripper instance and param2 GRIPPER_ACTION_RELEASE (0) or GRIPPER_ACTION_GRAB
(1), answers COMMAND_ACK and says what it did in a STATUSTEXT (PX4's payload deliverer,
ArduPilot's gripper library). Here the hook holds the cable of the vehicle's
cable-suspended load (vehicles.load): releasing opens it, the vehicle participant then
detaches the load (:func:`vehicles.load.release`). Grabbing again would need the hook to
catch a cable lying on the ground, which is not modelled: GRAB is accepted while the hook
is closed (nothing changes) and denied once it opened.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
RELEASE = mavlink.GRIPPER_ACTION_RELEASE
GRAB = mavlink.GRIPPER_ACTION_GRAB
INSTANCE = 1
"""The one gripper of a vehicle; param1 = 0 also names it (PX4 ignores the instance)."""


class Gripper:
    """The cargo hook of one vehicle.

    Parameters
    ----------
    fitted : bool
        Whether the vehicle has a hook (a quadrotor carrying a cable-suspended load).

    Attributes
    ----------
    released_us : int or None
        Sim time the hook opened, us; None while it is closed.
    """

    def __init__(self, fitted: bool = False) -> None:
        self.fitted = fitted
        self.released_us: int | None = None

    @property
    def released(self) -> bool:
        """Whether the hook opened (the load is free)."""
        return self.released_us is not None

    def actuate(self, t_us: int, instance: float, action: float) -> tuple[int, str | None]:
        """MAV_CMD_DO_GRIPPER: the MAV_RESULT and the STATUSTEXT to send (or None)."""
        if not self.fitted:
            return UNSUPPORTED, "Gripper: none fitted"
        if not (math.isfinite(instance) and instance in (0.0, float(INSTANCE))):
            return DENIED, f"Gripper: no instance {instance:g} (this vehicle has gripper {INSTANCE})"
        if action == RELEASE:
            if self.released:
                return ACCEPTED, None
            self.released_us = int(t_us)
            return ACCEPTED, "Gripper released"
        if action == GRAB:
            if self.released:
                return DENIED, "Gripper: grabbing a released load is not modelled"
            return ACCEPTED, None
        return DENIED, f"Gripper: action {action:g} is neither release (0) nor grab (1)"
