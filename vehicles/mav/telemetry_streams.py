"""The telemetry messages a vehicle streams, built from its state at one instant (pure).

Each STREAM_NAMES entry (:mod:`vehicles.mav.streams`) maps to the
:mod:`vehicles.mav.telemetry` encoder of the ground truth, the commander's decision and,
for ATTITUDE_TARGET and VFR_HUD, the command the controller gives now.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import telemetry
from vehicles.mav.battery_failsafe import BatteryWarning
from vehicles.mav.config import EndpointConfig
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.types import VehicleCommand, VehicleSnapshot


class VehicleStatus(Protocol):
    """The commander's state the telemetry reports."""

    armed: bool
    mode: FlightMode
    failsafe: bool
    snapshot: VehicleSnapshot | None
    battery_warning: int  # vehicles.mav.battery_failsafe.BatteryWarning

    def landed_state(self) -> int: ...


class FenceStatus(Protocol):
    """Whether the geofence is breached (SYS_STATUS health)."""

    breached: bool


class TelemetryStreams:
    """Builds one vehicle's telemetry messages.

    Parameters
    ----------
    config : EndpointConfig
        Profile, home, gravity, magnetic field.
    status : VehicleStatus
        The commander.
    fence : FenceStatus
        The geofence monitor.
    vehicle_command : callable
        ``vehicle_command(t_us)``: the command the physics is given at ``t_us``.
    """

    def __init__(self, config: EndpointConfig, status: VehicleStatus, fence: FenceStatus,
                 vehicle_command: Callable[[int], VehicleCommand]) -> None:
        self._config, self._status, self._fence, self._command = config, status, fence, vehicle_command
        home, cmd = config.home, status
        self._builders: dict[str, Callable[[VehicleSnapshot, int], mavlink.MAVLink_message]] = {
            "HEARTBEAT": lambda snap, t: telemetry.heartbeat(config.profile.mav_type, cmd.mode, cmd.armed,
                                                             cmd.failsafe),
            "SYS_STATUS": lambda snap, t: telemetry.sys_status(snap, not fence.breached,
                                                               cmd.battery_warning < BatteryWarning.CRITICAL),
            "EXTENDED_SYS_STATE": lambda snap, t: telemetry.extended_sys_state(cmd.landed_state()),
            "ATTITUDE": telemetry.attitude,
            "ATTITUDE_QUATERNION": telemetry.attitude_quaternion,
            "LOCAL_POSITION_NED": telemetry.local_position_ned,
            "GLOBAL_POSITION_INT": lambda snap, t: telemetry.global_position_int(snap, home, t),
            "HIGHRES_IMU": lambda snap, t: telemetry.highres_imu(snap, home, config.magnetic_field_gauss, t),
            "ATTITUDE_TARGET": lambda snap, t: telemetry.attitude_target(vehicle_command(t), cmd.snapshot, t),
            "GPS_RAW_INT": lambda snap, t: telemetry.gps_raw_int(snap, home, t),
            "VFR_HUD": lambda snap, t: telemetry.vfr_hud(snap, vehicle_command(t), home),
            "HOME_POSITION": lambda snap, t: telemetry.home_position(home, t),
        }

    def message(self, name: str, t_us: int) -> mavlink.MAVLink_message:
        """The telemetry message ``name`` (a STREAM_NAMES entry) at ``t_us``; KeyError if unknown."""
        snap = self._status.snapshot or VehicleSnapshot.at_rest(gravity_mps2=self._config.gravity_mps2)
        return self._builders[name](snap, t_us)
