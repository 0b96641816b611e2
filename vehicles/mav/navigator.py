"""The navigator: owner of the plans and the current item, and what the auto modes fly (pure, sim time).

As PX4's navigator, it keeps the stored plans (mission, geofence, rally points; the
mission protocol, :mod:`vehicles.mav.mission_protocol`, is only their codec) and the
current mission item, and runs the mode the commander chose:

- Hold, Position, Takeoff and Land: a hold target (:class:`HoldTarget`), captured where
  the vehicle is when the mode is entered, raised by a takeoff, moved by DO_REPOSITION;
- Mission: the items one after another: takeoff (raised to MIS_TAKEOFF_ALT), waypoints
  (reached inside the item's acceptance radius, else NAV_ACC_RAD, and NAV_MC_ALT_RAD;
  param1 hold time, param4 yaw), loiter, change speed, land (fly over the point, then
  descend at MPC_LAND_SPEED) and return;
- Return: :mod:`vehicles.mav.rtl` (PX4's cone, RTL_DESCEND_ALT, RTL_LAND_DELAY, rally
  points with their altitude).

The heading follows the item's param4 or MPC_YAW_MODE, turning at MPC_YAWRAUTO_MAX
(:mod:`vehicles.mav.auto_yaw`); horizontal legs follow :mod:`vehicles.mav.leg_profile`.
Each reached item is reported (MISSION_ITEM_REACHED) and the new current one
(MISSION_CURRENT).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import euler_zxy_from_quaternion, heading_of_vector, yaw_ned_to_enu
from vehicles.mav.auto_yaw import YAW_FIRST, AutoYaw, heading_vector
from vehicles.mav.config import HomeConfig
from vehicles.mav.control_mode import NAVIGATED_MODES, TAKEOFF_ACCEPTANCE_M, HoldTarget, NavTarget
from vehicles.mav.geofence import points_from_items
from vehicles.mav.leg_profile import LegProfile
from vehicles.mav.mission_items import (CHANGE_SPEED, LAND, LOITER_UNLIM, RTL, TAKEOFF, WAYPOINT, YAW_ITEMS,
                                        item_position)
from vehicles.mav.mission_protocol import FENCE, MISSION, RALLY, MissionItem
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.rtl import ARRIVED_M, ARRIVED_SPEED2_M2PS2, LANDING_PHASES, MOVING_PHASES, ReturnFlight
from vehicles.mav.types import VehicleSnapshot

_HOME_M = np.zeros(3)


class Navigator:
    """Plans, current item and auto-mode references of one vehicle.

    Parameters
    ----------
    param : callable
        ``param(name, default)`` reading the live parameter table.
    home : HomeConfig
        Home (= ENU origin), where Return lands.
    events : list, optional
        Where (MAV_SEVERITY, text) STATUSTEXT events go (the endpoint's, shared with the
        commander, so they keep their order).

    Attributes
    ----------
    plans : dict
        mission_type -> list of MissionItem: the stored mission, fence and rally plans.
    current : int
        Current mission item (MISSION_CURRENT.seq), within the plan.
    reached : list of int
        Items reached since the caller last cleared the list (MISSION_ITEM_REACHED).
    current_changed : bool
        Set when ``current`` moved (MISSION_CURRENT); the caller clears it.
    finished : bool
        The mission's last item (or a Return) is done.
    snapshot : VehicleSnapshot or None
        The newest ground truth.
    nav_target : NavTarget or None
        The Mission / Return reference of the newest update.
    """

    def __init__(self, param: Callable[[str, float], float], home: HomeConfig,
                 events: list[tuple[int, str]] | None = None) -> None:
        self._param = param
        self.home = home
        self.plans: dict[int, list[MissionItem]] = {MISSION: [], FENCE: [], RALLY: []}
        self.current = 0
        self.reached: list[int] = []
        self.current_changed = False
        self.finished = False
        self.events = [] if events is None else events
        self.snapshot: VehicleSnapshot | None = None
        self.nav_target: NavTarget | None = None
        self._hold: tuple[np.ndarray, float] | None = None
        self._target: np.ndarray | None = None
        self._auto_yaw = AutoYaw()
        self._item_yaw = math.nan  # rad ENU, the current item's own heading (NaN: MPC_YAW_MODE)
        self._leg = LegProfile()
        self._return = ReturnFlight(param)
        self._return_item = False  # the Return is a mission item (not Return mode)
        self._cruise = math.nan
        self._phase = ""
        self._arrived_us: int | None = None

    @property
    def mission(self) -> list[MissionItem]:
        """The stored mission plan."""
        return self.plans[MISSION]

    @property
    def rally_m(self) -> list[np.ndarray]:
        """Rally points, m, ENU, shape (3,) each; Return lands at the closest of them and home."""
        return points_from_items(self.plans[RALLY], self.home)

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item; False (unchanged) when out of the plan."""
        if not 0 <= seq < max(1, len(self.mission)):
            return False
        self.current = seq
        return True

    # --- hold modes ----------------------------------------------------------------
    def capture_hold(self) -> None:
        """Hold where the vehicle is now, heading kept (none before any state)."""
        if self.snapshot is None:
            self._hold = None
            return
        yaw = euler_zxy_from_quaternion(self.snapshot.attitude_q)[2]
        self._hold = (np.array(self.snapshot.position_m, dtype=float), yaw)

    def hold_at(self, position_m: np.ndarray, yaw_rad: float) -> None:
        """Hold at ``position_m`` (m, ENU), heading ``yaw_rad`` (rad, ENU): DO_REPOSITION."""
        self._hold = (position_m, yaw_rad)

    def reposition(self, position_m: np.ndarray, yaw_rad: float) -> None:
        """DO_REPOSITION: hold at ``position_m`` (m, ENU; NaN entries: keep), heading ``yaw_rad``
        (rad, ENU; NaN: keep, or with MPC_YAW_MODE 0, 3 or 4 face the point when farther than
        NAV_ACC_RAD, as PX4's FlightTaskAuto)."""
        here = np.array(self.snapshot.position_m, dtype=float)
        target = np.where(np.isfinite(position_m), position_m, here)
        yaw = yaw_rad if math.isfinite(yaw_rad) else euler_zxy_from_quaternion(self.snapshot.attitude_q)[2]
        offset = target[:2] - here[:2]
        if not math.isfinite(yaw_rad) and int(self._param("MPC_YAW_MODE", 0)) in (0, 3, 4) \
                and math.hypot(*offset) > self._param("NAV_ACC_RAD", 2.0):
            yaw = heading_of_vector(offset)
        self.hold_at(target, yaw)

    def takeoff_altitude(self, up_m: float) -> float | None:
        """Where a takeoff to ``up_m`` (m, ENU z; NaN: MIS_TAKEOFF_ALT above here) climbs: raised
        to MIS_TAKEOFF_ALT as PX4's navigator does (INFO event); None unless above the vehicle."""
        z = float(self.snapshot.position_m[2])
        minimum = self._param("MIS_TAKEOFF_ALT", 2.5)
        target = z + minimum if math.isnan(up_m) else up_m
        if target < minimum:
            self.events.append((mavlink.MAV_SEVERITY_INFO, f"Using minimum takeoff altitude: {minimum:.2f} m"))
            target = minimum
        return target if target > z + TAKEOFF_ACCEPTANCE_M else None

    def set_hold_altitude(self, up_m: float) -> None:
        """Raise (or lower) the hold target to ``up_m``, m, ENU z: a takeoff."""
        self._hold[0][2] = up_m

    def hold_target(self) -> HoldTarget | None:
        """Where Hold, Position, Takeoff and Land keep the vehicle (None before any state)."""
        return None if self._hold is None else HoldTarget(*self._hold)

    # --- the commander's decisions -------------------------------------------------
    def activate(self, mode: FlightMode, armed: bool) -> None:
        """The commander entered ``mode`` (PX4 ``on_activation``): start what it flies."""
        if mode.holds_position:
            self.capture_hold()
        if self.snapshot is not None and armed:
            if mode is FlightMode.AUTO_MISSION:
                self.start_mission(self.mission, self.current, self.snapshot)
            elif mode is FlightMode.AUTO_RTL:
                self.start_return(self.snapshot)

    def update(self, t_us: int, snapshot: VehicleSnapshot, mode: FlightMode, armed: bool) -> bool:
        """Take the newest ground truth and advance ``mode``; whether a takeoff reached its altitude."""
        self.snapshot = snapshot
        if self._hold is None and mode.holds_position:
            self.capture_hold()
        if mode is FlightMode.AUTO_TAKEOFF and self._hold is not None:
            return abs(snapshot.position_m[2] - self._hold[0][2]) < TAKEOFF_ACCEPTANCE_M
        if mode in NAVIGATED_MODES and armed:
            self.nav_target = self.target(t_us, snapshot)
        return False

    # --- Mission and Return --------------------------------------------------------
    def _cruise_mps(self) -> float:
        return self._cruise if math.isfinite(self._cruise) else self._param("MPC_XY_CRUISE", 5.0)

    def start_mission(self, items: Sequence[MissionItem], current: int, snapshot: VehicleSnapshot) -> None:
        """Store ``items`` as the mission plan and fly it from ``current`` on, from the snapshot's pose."""
        self.plans[MISSION], self.finished = list(items), False
        self._auto_yaw.reset(euler_zxy_from_quaternion(snapshot.attitude_q)[2])
        self._cruise = math.nan
        self._activate(min(current, max(0, len(items) - 1)), snapshot)

    def start_return(self, snapshot: VehicleSnapshot) -> None:
        """Return mode (:mod:`vehicles.mav.rtl`)."""
        self._auto_yaw.reset(euler_zxy_from_quaternion(snapshot.attitude_q)[2])
        self._begin_return(snapshot, as_item=False)

    def _begin_return(self, snapshot: VehicleSnapshot, as_item: bool) -> None:
        self._return_item, self.finished, self._item_yaw = as_item, False, math.nan
        self._return.start(np.asarray(snapshot.position_m, dtype=float), self.rally_m)
        self._target = self._return.target_m.copy()
        self._new_leg(snapshot)
        self._phase = "return"

    def _activate(self, index: int, snapshot: VehicleSnapshot) -> None:
        items = self.mission
        self.current, self.current_changed, self._arrived_us = min(index, max(0, len(items) - 1)), True, None
        if index >= len(items):
            self.finished = True
            landed = self._phase == "landed"
            self._phase = "landed" if landed else "done"
            self.events.append((mavlink.MAV_SEVERITY_INFO,
                                "Mission finished, landed" if landed else "Mission finished, loitering"))
            return
        item = items[index]
        here = np.asarray(snapshot.position_m, dtype=float)
        self._phase = "fly"
        self._item_yaw = math.nan
        if item.command in YAW_ITEMS and math.isfinite(item.param4):
            self._item_yaw = yaw_ned_to_enu(math.radians(item.param4))
        if item.command == CHANGE_SPEED:
            if item.param2 > 0.0:
                self._cruise = item.param2
            self._complete(snapshot)
        elif item.command == RTL:
            self._begin_return(snapshot, as_item=True)
        elif item.command == TAKEOFF:
            up = item_position(item, self.home, here)[2]
            minimum = self._param("MIS_TAKEOFF_ALT", 2.5)
            if up < minimum:
                self.events.append((mavlink.MAV_SEVERITY_INFO,
                                    f"Using minimum takeoff altitude: {minimum:.2f} m"))
                up = minimum
            self._target = np.array([here[0], here[1], up])
        else:
            self._target = item_position(item, self.home, here)
            if item.command == LAND:
                self._target[2] = here[2]
                self._phase = "land-approach"
        if self._target is not None and item.command not in (CHANGE_SPEED, RTL):
            self._new_leg(snapshot)

    def _new_leg(self, snapshot: VehicleSnapshot) -> None:
        self._leg.start(snapshot.position_m, self._target, snapshot.velocity_mps, self._cruise_mps())
        self._auto_yaw.new_target()

    def _complete(self, snapshot: VehicleSnapshot) -> None:
        self.reached.append(self.current)
        self._activate(self.current + 1, snapshot)

    def _acceptance(self) -> float:
        items = self.mission
        item = items[self.current] if self.current < len(items) else None
        if item is not None and item.command == WAYPOINT and item.param2 > 0.0:
            return item.param2
        return self._param("NAV_ACC_RAD", 2.0)

    def _advance_return(self, t_us: int, snapshot: VehicleSnapshot) -> None:
        if self._return.advance(t_us, snapshot):
            self._target = self._return.target_m.copy()
            self._new_leg(snapshot)
        self._target = self._return.target_m.copy()
        if self._return.phase == "landed":
            self._phase = "landed"
            if self._return_item:
                self._complete(snapshot)
            else:
                self.finished = True

    def target(self, t_us: int, snapshot: VehicleSnapshot) -> NavTarget | None:
        """Advance the plan with the newest state; the reference to fly now (None: idle)."""
        if self._target is None:
            return None
        here = np.asarray(snapshot.position_m, dtype=float)
        horizontal = math.hypot(*(self._target[:2] - here[:2]))
        vertical = abs(float(self._target[2] - here[2]))
        alt_rad = self._param("NAV_MC_ALT_RAD", 0.8)
        phase = self._phase
        if phase == "return":
            self._advance_return(t_us, snapshot)
        elif phase == "land-approach" and horizontal < min(self._acceptance(), ARRIVED_M) \
                and snapshot.velocity_mps[:2] @ snapshot.velocity_mps[:2] < ARRIVED_SPEED2_M2PS2:
            self._phase = "land-descend"
        elif phase == "land-descend" and snapshot.landed:
            self._phase = "landed"
            self._complete(snapshot)
        elif phase == "fly":
            self._fly(t_us, snapshot, horizontal, vertical, alt_rad)
        returning = self._phase == "return"
        landing = self._phase in ("land-descend", "landed") or (returning and self._return.phase in LANDING_PHASES)
        mode = int(self._param("MPC_YAW_MODE", 0))
        acceptance = self._acceptance() if self._phase == "fly" else self._param("NAV_ACC_RAD", 2.0)
        yaw = self._auto_yaw.update(
            t_us, self._item_yaw, heading_vector(mode, here, self._target, snapshot.velocity_mps, _HOME_M),
            acceptance, math.radians(self._param("MPC_YAWRAUTO_MAX", 45.0)))
        position, velocity = self._target.copy(), np.zeros(3)
        if self._phase in ("fly", "land-approach") or (returning and self._return.phase in MOVING_PHASES):
            if mode == YAW_FIRST and not self._auto_yaw.aligned:
                self._leg.hold()  # turn over the leg's start, then go
            else:
                self._leg.step(t_us, self._cruise_mps(), self._param("MPC_ACC_HOR", 3.0),
                               self._param("MPC_JERK_AUTO", 4.0))
            position[:2], velocity[:2] = self._leg.position_m, self._leg.velocity_mps
        return NavTarget(position, yaw, self._cruise_mps(), landing, velocity)

    def _fly(self, t_us: int, snapshot: VehicleSnapshot, horizontal: float, vertical: float,
             alt_rad: float) -> None:
        item = self.mission[self.current]
        if item.command == TAKEOFF:
            if vertical < min(alt_rad, TAKEOFF_ACCEPTANCE_M):
                self._complete(snapshot)
            return
        if horizontal >= self._acceptance() or vertical >= alt_rad:
            return
        if item.command == LOITER_UNLIM:
            return
        hold_s = item.param1 if math.isfinite(item.param1) and item.param1 > 0.0 else 0.0
        if self._arrived_us is None:
            self._arrived_us = t_us
        if t_us - self._arrived_us >= hold_s * 1e6:
            self._complete(snapshot)
