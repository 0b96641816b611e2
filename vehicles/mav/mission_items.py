"""The mission items a multicopter flies, and where each one is (pure).

The commands of a MISSION plan the navigator executes (:mod:`vehicles.mav.mission_protocol`
lists what a plan may hold) and :func:`item_position`, the ENU point of an item about home.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.config import HomeConfig
from vehicles.mav.mission_protocol import MissionItem
from vehicles.mav.telemetry import enu_from_geodetic

WAYPOINT, LOITER_UNLIM, LOITER_TIME = (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM,
                                        mavlink.MAV_CMD_NAV_LOITER_TIME)
RTL, LAND, TAKEOFF = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_TAKEOFF
CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
YAW_ITEMS = (WAYPOINT, LOITER_UNLIM, LOITER_TIME, TAKEOFF)  # param4: yaw, deg NED
POSITION_ITEMS = frozenset((WAYPOINT, LOITER_UNLIM, LOITER_TIME, LAND, TAKEOFF))
"""The mission items the vehicle flies to (:func:`item_position`)."""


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
