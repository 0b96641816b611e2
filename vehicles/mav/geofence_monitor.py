"""Geofence enforcement of one vehicle: breach state, STATUSTEXT and GF_ACTION (pure, sim time).

Every update checks the ground-truth position against the stored FENCE plan and
GF_MAX_HOR_DIST / GF_MAX_VER_DIST (:func:`vehicles.mav.geofence.breach_reason`), and with
GF_PREDICT (PX4's default) also the point where the vehicle would stop braking at
MPC_ACC_HOR. While either is outside, ``breached`` is set (SYS_STATUS clears its GEOFENCE
health bit). Once per breach, armed and in the air, the vehicle says so (CRITICAL
"Geofence violation: ...") and takes GF_ACTION as PX4 does: 0 none, 1 warning only,
2 Hold (predicted: at the last point inside along its path, HOLD_MARGIN_M short of the
boundary, as PX4's breach avoidance; else where it is), 3 Return, 4 terminate (motors off,
as PX4 with the CBRK_FLIGHTTERM breaker released), 5 Land. The action re-arms when the
vehicle is back inside, its braking point REARM_CLEARANCE_M from any boundary (so settling
onto a hold point near the edge does not trigger it again).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

import numpy as np

from bridge.geometry import euler_zxy_from_quaternion
from vehicles.mav.config import HomeConfig
from vehicles.mav.geofence import (Fence, braking_point, breach_reason, clearance, fence_from_items,
                                   last_inside)
from vehicles.mav.mission_protocol import MissionItem
from vehicles.mav.mission_items import POSITION_ITEMS, item_position
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.types import VehicleSnapshot

if TYPE_CHECKING:
    from vehicles.mav.commander import Commander

GF_NONE, GF_WARN, GF_HOLD, GF_RETURN, GF_TERMINATE, GF_LAND = range(6)
HOLD_MARGIN_M = 1.0  # a predicted breach holds this far short of the boundary (the hold cascade overshoots ~0.5 m from 5 m/s)
REARM_CLEARANCE_M = 0.25  # the action re-arms once the braking point is this far inside (no chatter)
_DEFAULTS = {"GF_ACTION": GF_HOLD, "GF_MAX_HOR_DIST": 0.0, "GF_MAX_VER_DIST": 0.0, "GF_PREDICT": 1,
             "MPC_ACC_HOR": 3.0}
_ACTION_WORDS = {GF_WARN: "", GF_HOLD: ", Hold", GF_RETURN: ", Return", GF_TERMINATE: ", terminating",
                 GF_LAND: ", Land"}


class GeofenceMonitor:
    """Checks one vehicle against its fence and applies GF_ACTION through its Commander.

    Parameters
    ----------
    commander : Commander
        The vehicle's commander (parameters, mode changes, STATUSTEXT events).
    home : HomeConfig
        Home, the ENU origin the fence is placed about.

    Attributes
    ----------
    fence : Fence
        Areas of the stored FENCE plan.
    breached : bool
        The last checked position, or its braking point (GF_PREDICT), was outside the fence.
    reason : str or None
        Why (``breach_reason``).
    """

    def __init__(self, commander: "Commander", home: HomeConfig) -> None:
        self._commander = commander
        self._home = home
        self.fence = Fence()
        self.breached = False
        self.reason: str | None = None
        self._acted = False

    def _param(self, name: str) -> float:  # a kind without the parameter: PX4's default
        params = self._commander.params
        return params.get(name) if name in params else _DEFAULTS[name]

    def arming_refusal(self) -> str | None:
        """PX4's preflight geofence check: no arming outside the fence (unless GF_ACTION is 0)."""
        if self.breached and int(self._param("GF_ACTION")) != GF_NONE:
            return "vehicle outside geofence"
        return None

    def mission_refusal(self, items: Sequence[MissionItem]) -> str | None:
        """PX4's mission feasibility check: a mission with a waypoint outside the fence (or
        beyond GF_MAX_HOR_DIST / GF_MAX_VER_DIST) does not start; items are numbered from 1."""
        if int(self._param("GF_ACTION")) == GF_NONE:
            return None
        here = (np.zeros(3) if self._commander.snapshot is None
                else np.asarray(self._commander.snapshot.position_m, dtype=float))
        limits = (self._param("GF_MAX_HOR_DIST"), self._param("GF_MAX_VER_DIST"))
        for number, item in enumerate(items, start=1):
            if item.command in POSITION_ITEMS and breach_reason(
                    self.fence, item_position(item, self._home, here), *limits) is not None:
                return f"Geofence violation for waypoint {number}"
        return None

    def set_plan(self, items: Sequence[MissionItem]) -> None:
        """Take a newly stored (or cleared) FENCE plan."""
        self.fence = fence_from_items(items, self._home)

    def update(self, t_us: int, snapshot: VehicleSnapshot) -> None:
        """Check ``snapshot``'s position; on a new breach in flight, warn and act."""
        cmd = self._commander
        limits = (self._param("GF_MAX_HOR_DIST"), self._param("GF_MAX_VER_DIST"))
        if self.fence.empty and not (limits[0] > 0.0 or limits[1] > 0.0):
            # nothing to break (no area, both distances disabled): inside, every boundary at infinity
            self.reason, self.breached, self._acted = None, False, False
            return
        here = np.asarray(snapshot.position_m, dtype=float)
        stop = here
        if int(self._param("GF_PREDICT")) and not snapshot.landed:
            stop = braking_point(here, snapshot.velocity_mps, self._param("MPC_ACC_HOR"))
        outside_now = breach_reason(self.fence, here, *limits)
        self.reason = outside_now or breach_reason(self.fence, stop, *limits)
        self.breached = self.reason is not None
        if not self.breached:
            if clearance(self.fence, stop, *limits) > REARM_CLEARANCE_M:
                self._acted = False
            return
        action = int(self._param("GF_ACTION"))
        if self._acted or action == GF_NONE or not cmd.armed or snapshot.landed:
            return
        self._acted = True
        cmd.events.append((mavlink.MAV_SEVERITY_CRITICAL,
                           f"Geofence violation: {self.reason}{_ACTION_WORDS.get(action, '')}"))
        if action == GF_HOLD:  # only a flying (multicopter) vehicle gets here: a rover is landed
            hold = here
            if outside_now is None:  # predicted: stop inside, short of the boundary
                edge = last_inside(self.fence, here, stop, *limits)
                path = np.linalg.norm(edge - here)
                hold = here + (edge - here) * max(path - HOLD_MARGIN_M, 0.0) / max(path, 1e-9)
            yaw = euler_zxy_from_quaternion(snapshot.attitude_q)[2]  # keep the nose
            cmd.reposition(t_us, np.array([hold[0], hold[1], math.nan]), yaw)
        elif action == GF_RETURN:
            cmd.set_mode(t_us, FlightMode.AUTO_RTL)
        elif action == GF_LAND:
            cmd.land(t_us)
        elif action == GF_TERMINATE:
            cmd.arm(t_us, False, True)
