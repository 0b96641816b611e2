"""What a PX4 multicopter flies in Mission and Return mode (pure, sim time).

The navigator turns the stored mission (vehicles.mav.mission_protocol) or the return
to home into a position reference for the hold/track controller
(:func:`vehicles.mav.position_hold.quadrotor_track`), one item after another, as PX4's
navigator does: takeoff (raised to MIS_TAKEOFF_ALT), waypoints (reached inside the
item's acceptance radius, else NAV_ACC_RAD, and NAV_MC_ALT_RAD; param1 hold time,
param4 yaw), loiter, change speed, land (fly over the point, then descend at
MPC_LAND_SPEED) and return (climb to RTL_RETURN_ALT, fly to the closest of home and the
rally points, land there: RTL_TYPE 0). The heading follows the item's param4 or
MPC_YAW_MODE, turning at MPC_YAWRAUTO_MAX (:mod:`vehicles.mav.auto_yaw`). Each reached
item is reported (MISSION_ITEM_REACHED) and the new current one (MISSION_CURRENT).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.frames import euler_zxy_from_quat, yaw_ned_to_enu
from vehicles.mav.auto_yaw import YAW_FIRST, AutoYaw, heading_vector
from vehicles.mav.config import HomeConfig
from vehicles.mav.control_mode import NavTarget
from vehicles.mav.leg_profile import LegProfile
from vehicles.mav.mission_protocol import MissionItem
from vehicles.mav.telemetry import enu_from_geodetic
from vehicles.mav.types import VehicleSnapshot

_WAYPOINT, _LOITER_UNLIM, _LOITER_TIME = (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM,
                                          mavlink.MAV_CMD_NAV_LOITER_TIME)
_RTL, _LAND, _TAKEOFF = (mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_NAV_LAND,
                         mavlink.MAV_CMD_NAV_TAKEOFF)
_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
_YAW_ITEMS = (_WAYPOINT, _LOITER_UNLIM, _LOITER_TIME, _TAKEOFF)  # param4: yaw, deg NED
POSITION_ITEMS = frozenset((_WAYPOINT, _LOITER_UNLIM, _LOITER_TIME, _LAND, _TAKEOFF))
"""The mission items the vehicle flies to (:func:`item_position`)."""
_MOVING_PHASES = ("fly", "home", "rtl-home", "land-approach")  # horizontal legs (yaw first waits)
_HOME_M = np.zeros(3)


def item_position(item: MissionItem, home: HomeConfig, here_m: np.ndarray) -> np.ndarray:
    """ENU point of a mission item (lat = lon = 0 or NaN altitude: the current one)."""
    if item.x == 0 and item.y == 0:
        east, north = float(here_m[0]), float(here_m[1])
        up = item.z if item.relative_alt else item.z - home.alt_m
    else:
        alt = item.z + home.alt_m if item.relative_alt else item.z
        east, north, up = enu_from_geodetic(item.x * 1e-7, item.y * 1e-7, alt, home)
    if not math.isfinite(up):
        up = float(here_m[2])
    return np.array([east, north, up])


def return_destination(here_m: np.ndarray, rally_m: Sequence[np.ndarray]) -> np.ndarray:
    """Where Return lands (PX4 RTL_TYPE 0): the horizontally closest of home and the rally
    points, m, ENU x and y, shape (2,)."""
    best = np.zeros(2)
    for point in rally_m:
        if math.dist(point[:2], here_m[:2]) < math.dist(best, here_m[:2]):
            best = np.asarray(point[:2], dtype=float)
    return best


class Navigator:
    """Mission and Return execution of one multicopter.

    Parameters
    ----------
    param : callable
        ``param(name, default)`` reading the live parameter table.
    home : HomeConfig
        Home (= ENU origin), where Return lands.

    Attributes
    ----------
    current : int
        Current mission item.
    reached : list of int
        Items reached since the caller last cleared the list (MISSION_ITEM_REACHED).
    current_changed : bool
        Set when ``current`` moved (MISSION_CURRENT); the caller clears it.
    finished : bool
        The mission's last item is done.
    events : list of (severity, text)
    rally_m : list of ndarray
        Rally points, m, ENU, shape (3,) each (the endpoint keeps them up to date); Return
        lands at the closest of them and home.
    """

    def __init__(self, param: Callable[[str, float], float], home: HomeConfig) -> None:
        self._param = param
        self.home = home
        self.items: Sequence[MissionItem] = ()
        self.current = 0
        self.reached: list[int] = []
        self.current_changed = False
        self.finished = False
        self.events: list[tuple[int, str]] = []
        self.rally_m: list[np.ndarray] = []
        self._target: np.ndarray | None = None
        self._auto_yaw = AutoYaw()
        self._item_yaw = math.nan  # rad ENU, the current item's own heading (NaN: MPC_YAW_MODE)
        self._leg = LegProfile()
        self._return_xy = np.zeros(2)
        self._cruise = math.nan
        self._phase = ""
        self._arrived_us: int | None = None
        self._returning = False

    def _cruise_mps(self) -> float:
        return self._cruise if math.isfinite(self._cruise) else self._param("MPC_XY_CRUISE", 5.0)

    def start_mission(self, items: Sequence[MissionItem], current: int, snapshot: VehicleSnapshot) -> None:
        """Fly ``items`` from ``current`` on, starting at the snapshot's pose."""
        self.items, self._returning, self.finished = items, False, False
        self._auto_yaw.reset(euler_zxy_from_quat(snapshot.attitude_q)[2])
        self._cruise = math.nan
        self._activate(min(current, max(0, len(items) - 1)), snapshot)

    def start_return(self, snapshot: VehicleSnapshot) -> None:
        """Return: climb to RTL_RETURN_ALT (if lower), fly over the closest of home and the
        rally points, land."""
        self._auto_yaw.reset(euler_zxy_from_quat(snapshot.attitude_q)[2])
        self._begin_return(snapshot)

    def _begin_return(self, snapshot: VehicleSnapshot) -> None:
        self._returning, self.finished, self._item_yaw = True, False, math.nan
        here = np.asarray(snapshot.position_m, dtype=float)
        self._return_xy = return_destination(here, self.rally_m)
        climb = max(float(here[2]), self._param("RTL_RETURN_ALT", 60.0))
        self._target = np.array([here[0], here[1], climb])
        self._new_leg(snapshot)
        self._phase = "climb"

    def _activate(self, index: int, snapshot: VehicleSnapshot) -> None:
        self.current, self.current_changed, self._arrived_us = index, True, None
        if index >= len(self.items):
            self.finished = True
            landed = self._phase == "landed"
            self._phase = "landed" if landed else "done"
            self.events.append((mavlink.MAV_SEVERITY_INFO,
                                "Mission finished, landed" if landed else "Mission finished, loitering"))
            return
        item = self.items[index]
        here = np.asarray(snapshot.position_m, dtype=float)
        self._phase = "fly"
        self._item_yaw = math.nan
        if item.command in _YAW_ITEMS and math.isfinite(item.param4):
            self._item_yaw = yaw_ned_to_enu(math.radians(item.param4))
        if item.command == _CHANGE_SPEED:
            if item.param2 > 0.0:
                self._cruise = item.param2
            self._complete(snapshot)
        elif item.command == _RTL:
            self._begin_return(snapshot)
            self._returning = False  # keep reporting this item as current
            self._phase = "rtl-climb"
        elif item.command == _TAKEOFF:
            up = item_position(item, self.home, here)[2]
            minimum = self._param("MIS_TAKEOFF_ALT", 2.5)
            if up < minimum:
                self.events.append((mavlink.MAV_SEVERITY_INFO,
                                    f"Using minimum takeoff altitude: {minimum:.2f} m"))
                up = minimum
            self._target = np.array([here[0], here[1], up])
        else:
            self._target = item_position(item, self.home, here)
            if item.command == _LAND:
                self._target[2] = here[2]
                self._phase = "land-approach"
        if self._target is not None:
            self._new_leg(snapshot)

    def _new_leg(self, snapshot: VehicleSnapshot) -> None:
        self._leg.start(snapshot.position_m, self._target, snapshot.velocity_mps, self._cruise_mps())
        self._auto_yaw.new_target()

    def _complete(self, snapshot: VehicleSnapshot) -> None:
        self.reached.append(self.current)
        self._activate(self.current + 1, snapshot)

    def _acceptance(self) -> float:
        item = self.items[self.current] if self.current < len(self.items) else None
        if item is not None and item.command == _WAYPOINT and item.param2 > 0.0:
            return item.param2
        return self._param("NAV_ACC_RAD", 2.0)

    def target(self, t_us: int, snapshot: VehicleSnapshot) -> NavTarget | None:
        """Advance the plan with the newest state; the reference to fly now (None: idle)."""
        if self._target is None:
            return None
        here = np.asarray(snapshot.position_m, dtype=float)
        horizontal = math.hypot(*(self._target[:2] - here[:2]))
        vertical = abs(float(self._target[2] - here[2]))
        alt_rad = self._param("NAV_MC_ALT_RAD", 0.8)
        phase = self._phase
        if phase in ("climb", "rtl-climb") and vertical < alt_rad:
            self._target = np.array([self._return_xy[0], self._return_xy[1], self._target[2]])
            self._new_leg(snapshot)
            self._phase = "rtl-home" if phase == "rtl-climb" else "home"
        elif phase in ("home", "rtl-home", "land-approach") and horizontal < min(self._acceptance(), 0.5) \
                and snapshot.velocity_mps[:2] @ snapshot.velocity_mps[:2] < 0.04:
            self._phase = "land-descend" if phase == "land-approach" else f"{phase}-descend"
        elif phase.endswith("descend") and snapshot.landed:
            self._phase = "landed"
            if phase == "home-descend":
                self.finished = True
            else:
                self._complete(snapshot)
        elif phase == "fly":
            self._fly(t_us, snapshot, horizontal, vertical, alt_rad)
        landing = self._phase.endswith("descend") or self._phase == "landed"
        mode = int(self._param("MPC_YAW_MODE", 0))
        acceptance = self._acceptance() if self._phase == "fly" else self._param("NAV_ACC_RAD", 2.0)
        yaw = self._auto_yaw.update(
            t_us, self._item_yaw, heading_vector(mode, here, self._target, snapshot.velocity_mps, _HOME_M),
            acceptance, math.radians(self._param("MPC_YAWRAUTO_MAX", 45.0)))
        position, velocity = self._target.copy(), np.zeros(3)
        if self._phase in _MOVING_PHASES:
            if mode == YAW_FIRST and not self._auto_yaw.aligned:
                self._leg.hold()  # turn over the leg's start, then go
            else:
                self._leg.step(t_us, self._cruise_mps(), self._param("MPC_ACC_HOR", 3.0),
                               self._param("MPC_JERK_AUTO", 4.0))
            position[:2], velocity[:2] = self._leg.position_m, self._leg.velocity_mps
        return NavTarget(position, yaw, self._cruise_mps(), landing, velocity)

    def _fly(self, t_us: int, snapshot: VehicleSnapshot, horizontal: float, vertical: float,
             alt_rad: float) -> None:
        item = self.items[self.current]
        if item.command == _TAKEOFF:
            if vertical < min(alt_rad, 0.2):
                self._complete(snapshot)
            return
        if horizontal >= self._acceptance() or vertical >= alt_rad:
            return
        if item.command == _LOITER_UNLIM:
            return
        hold_s = item.param1 if math.isfinite(item.param1) and item.param1 > 0.0 else 0.0
        if self._arrived_us is None:
            self._arrived_us = t_us
        if t_us - self._arrived_us >= hold_s * 1e6:
            self._complete(snapshot)
