"""PX4 flight modes and their MAVLink encoding (``px4_custom_mode.h``).

PX4 reports its mode in HEARTBEAT.custom_mode as a union: bits 0-15 reserved, main mode
in bits 16-23, sub mode in bits 24-31. HEARTBEAT.base_mode carries
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED and the summary flags
(manual input, stabilize, guided, auto) PX4 derives from its navigation state.
"""

from __future__ import annotations

import enum

from pymavlink.dialects.v20 import common as mavlink


class MainMode(enum.IntEnum):
    """PX4_CUSTOM_MAIN_MODE_*."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    RATTITUDE = 8


class AutoSubMode(enum.IntEnum):
    """PX4_CUSTOM_SUB_MODE_AUTO_* (sub mode of MainMode.AUTO)."""

    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


class FlightMode(enum.Enum):
    """The flight modes a skyground vehicle reports, as ``(main mode, sub mode)``."""

    MANUAL = (MainMode.MANUAL, 0)
    ALTCTL = (MainMode.ALTCTL, 0)
    POSCTL = (MainMode.POSCTL, 0)
    AUTO_READY = (MainMode.AUTO, AutoSubMode.READY)
    AUTO_TAKEOFF = (MainMode.AUTO, AutoSubMode.TAKEOFF)
    AUTO_LOITER = (MainMode.AUTO, AutoSubMode.LOITER)
    AUTO_MISSION = (MainMode.AUTO, AutoSubMode.MISSION)
    AUTO_RTL = (MainMode.AUTO, AutoSubMode.RTL)
    AUTO_LAND = (MainMode.AUTO, AutoSubMode.LAND)
    ACRO = (MainMode.ACRO, 0)
    OFFBOARD = (MainMode.OFFBOARD, 0)
    STABILIZED = (MainMode.STABILIZED, 0)
    RATTITUDE = (MainMode.RATTITUDE, 0)

    @property
    def main_mode(self) -> int:
        """PX4 main mode number."""
        return int(self.value[0])

    @property
    def sub_mode(self) -> int:
        """PX4 sub mode number (0 where the main mode has none)."""
        return int(self.value[1])

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode: main mode in bits 16-23, sub mode in bits 24-31."""
        return encode_custom_mode(self.main_mode, self.sub_mode)

    @property
    def holds_position(self) -> bool:
        """Whether the vehicle itself closes the position loop in this mode."""
        return self in (FlightMode.POSCTL, FlightMode.AUTO_READY, FlightMode.AUTO_LOITER,
                        FlightMode.AUTO_TAKEOFF, FlightMode.AUTO_LAND)


def encode_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """Pack PX4 main and sub mode into the 32-bit HEARTBEAT.custom_mode."""
    return ((int(main_mode) & 0xFF) << 16) | ((int(sub_mode) & 0xFF) << 24)


def decode_custom_mode(custom_mode: int) -> tuple[int, int]:
    """Unpack HEARTBEAT.custom_mode into ``(main mode, sub mode)``."""
    custom_mode = int(custom_mode) & 0xFFFFFFFF
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def mode_from_px4(main_mode: int, sub_mode: int) -> FlightMode | None:
    """FlightMode of a PX4 ``(main, sub)`` pair, as DO_SET_MODE sends it; None if unknown.

    AUTO needs one of its sub modes; main modes without sub modes accept sub mode 0 only
    (POSCTL's ORBIT sub mode 1 is not simulated).
    """
    for mode in FlightMode:
        if mode.main_mode == main_mode and mode.sub_mode == sub_mode:
            return mode
    return None


def base_mode_flags(mode: FlightMode, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 fills it for ``mode`` (mavlink_messages.cpp)."""
    flags = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    if mode in (FlightMode.MANUAL, FlightMode.ACRO, FlightMode.RATTITUDE, FlightMode.STABILIZED,
                FlightMode.ALTCTL, FlightMode.POSCTL):
        flags |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode in (FlightMode.STABILIZED, FlightMode.ALTCTL, FlightMode.POSCTL, FlightMode.RATTITUDE):
        flags |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode.main_mode == MainMode.AUTO:
        flags |= (mavlink.MAV_MODE_FLAG_AUTO_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
                  | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED)
    if mode is FlightMode.OFFBOARD:
        flags |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    return flags


def mode_name(mode: FlightMode) -> str:
    """Human-readable PX4 name, as QGC shows it ("Hold" for AUTO_LOITER)."""
    names = {
        FlightMode.MANUAL: "Manual", FlightMode.ALTCTL: "Altitude", FlightMode.POSCTL: "Position",
        FlightMode.AUTO_READY: "Ready", FlightMode.AUTO_TAKEOFF: "Takeoff",
        FlightMode.AUTO_LOITER: "Hold", FlightMode.AUTO_MISSION: "Mission",
        FlightMode.AUTO_RTL: "Return", FlightMode.AUTO_LAND: "Land", FlightMode.ACRO: "Acro",
        FlightMode.OFFBOARD: "Offboard", FlightMode.STABILIZED: "Stabilized",
        FlightMode.RATTITUDE: "Rattitude",
    }
    return names[mode]
