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
from vehicles.mav.config import EndpointConfig
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.types import VehicleCommand, VehicleSnapshot


class VehicleStatus(Protocol):
    """The commander's state the telemetry reports."""

    armed: bool
    mode: FlightMode
    failsafe: bool
    snapshot: VehicleSnapshot | None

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

    def message(self, name: str, t_us: int) -> mavlink.MAVLink_message:
        """The telemetry message ``name`` (a STREAM_NAMES entry) at ``t_us``; KeyError if unknown."""
        cfg, cmd = self._config, self._status
        snap = cmd.snapshot or VehicleSnapshot.at_rest(gravity_mps2=cfg.gravity_mps2)
        home = cfg.home
        builders = {
            "HEARTBEAT": lambda: telemetry.heartbeat(cfg.profile.mav_type, cmd.mode, cmd.armed, cmd.failsafe),
            "SYS_STATUS": lambda: telemetry.sys_status(snap, not self._fence.breached),
            "EXTENDED_SYS_STATE": lambda: telemetry.extended_sys_state(cmd.landed_state()),
            "ATTITUDE": lambda: telemetry.attitude(snap, t_us),
            "ATTITUDE_QUATERNION": lambda: telemetry.attitude_quaternion(snap, t_us),
            "LOCAL_POSITION_NED": lambda: telemetry.local_position_ned(snap, t_us),
            "GLOBAL_POSITION_INT": lambda: telemetry.global_position_int(snap, home, t_us),
            "HIGHRES_IMU": lambda: telemetry.highres_imu(snap, home, cfg.magnetic_field_gauss, t_us),
            "ATTITUDE_TARGET": lambda: telemetry.attitude_target(self._command(t_us), cmd.snapshot, t_us),
            "GPS_RAW_INT": lambda: telemetry.gps_raw_int(snap, home, t_us),
            "VFR_HUD": lambda: telemetry.vfr_hud(snap, self._command(t_us), home),
            "HOME_POSITION": lambda: telemetry.home_position(home, t_us),
        }
        return builders[name]()
