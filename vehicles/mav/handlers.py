"""COMMAND_LONG / COMMAND_INT and SET_MODE of a vehicle: decoded, decided, acknowledged.

Each command is decoded here (frames, units, NED to ENU), decided by the commander (or
answered from the streams, the mission store or the telemetry), and acknowledged with
COMMAND_ACK. The handlers see only :class:`CommandPorts`, the few parts of the vehicle a
command may touch, not the endpoint.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.config import HomeConfig
from vehicles.mav.gripper import Gripper
from vehicles.mav.outbox import Outbox
from vehicles.mav.profile import VehicleProfile
from vehicles.mav.px4_modes import FlightMode, decode_custom_mode, mode_from_px4
from vehicles.mav.streams import STREAM_IDS, StreamScheduler
from vehicles.mav.telemetry import autopilot_version, enu_from_geodetic, home_position

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
FORCE_MAGIC = 21196  # param2 of ARM_DISARM that forces arming/disarming (PX4, ArduPilot)


class Decisions(Protocol):
    """The commander's commands, each returning a MAV_RESULT."""

    def arm(self, t_us: int, arm: bool, force: bool) -> int: ...

    def set_mode(self, t_us: int, mode: FlightMode) -> int: ...

    def takeoff(self, t_us: int, up_m: float) -> int: ...

    def land(self, t_us: int) -> int: ...

    def reposition(self, t_us: int, position_m: np.ndarray, yaw_rad: float) -> int: ...


class CurrentItem(Protocol):
    """The mission protocol's view of the plan: the current item, settable."""

    current: int
    mission: Sequence

    def set_current(self, seq: int) -> bool: ...


@dataclasses.dataclass(frozen=True)
class CommandPorts:
    """What a command may touch.

    outbox : where ACKs and replies go; decisions : the commander; missions : the current
    mission item; jump_to_current : called after the current item changed (in flight, go
    there); streams : message intervals; telemetry : ``telemetry(name, t_us)``, a stream
    message now; profile, home, system_id : the vehicle's kind, home and MAVLink id;
    gripper : its cargo hook (DO_GRIPPER).
    """

    outbox: Outbox
    decisions: Decisions
    missions: CurrentItem
    jump_to_current: Callable[[], None]
    streams: StreamScheduler
    telemetry: Callable[[str, int], mavlink.MAVLink_message]
    profile: VehicleProfile
    home: HomeConfig
    system_id: int
    gripper: Gripper


def _command_params(msg: mavlink.MAVLink_message) -> list[float]:
    """param1..param7 of COMMAND_LONG, or of COMMAND_INT (x, y as floats; z)."""
    if msg.get_type() == "COMMAND_LONG":
        return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                msg.param7]
    return [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z]


class CommandHandlers:
    """Stateless handlers of one vehicle's commands (ACK, STATUSTEXT, replies).

    Parameters
    ----------
    ports : CommandPorts
    """

    def __init__(self, ports: CommandPorts) -> None:
        self._ports = ports
        self._out = ports.outbox

    def _ack(self, msg: mavlink.MAVLink_message, result: int) -> None:
        if result != ACCEPTED:
            self._out.counters.rejected_commands += 1
        self._out.send(mavlink.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _deny(self, msg: mavlink.MAVLink_message, text: str) -> None:
        self._out.statustext(mavlink.MAV_SEVERITY_WARNING, text)
        self._ack(msg, DENIED)

    def command(self, msg: mavlink.MAVLink_message, t_us: int) -> None:
        """Execute a COMMAND_LONG/COMMAND_INT and ACK it (every one gets an ACK)."""
        ports, cmd, out = self._ports, self._ports.decisions, self._out
        p = _command_params(msg)
        c = msg.command
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] not in (0.0, 1.0):
                return self._deny(msg, f"ARM_DISARM param1 {p[0]:.3g} not 0 or 1")
            self._ack(msg, cmd.arm(t_us, p[0] == 1.0, p[1] == FORCE_MAGIC))
        elif c == mavlink.MAV_CMD_DO_SET_MODE:
            if not all(math.isfinite(v) and v == int(v) and 0 <= v <= 255 for v in p[:3]):
                return self._deny(msg, "DO_SET_MODE: mode numbers out of range")
            self._ack(msg, self._set_mode(int(p[0]), int(p[1]), int(p[2]), t_us))
        elif c == mavlink.MAV_CMD_NAV_TAKEOFF:
            alt = p[6] if math.isfinite(p[6]) else math.nan
            if msg.get_type() == "COMMAND_INT" and msg.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
                up = alt
            else:
                up = alt - ports.home.alt_m
            self._ack(msg, cmd.takeoff(t_us, up))
        elif c == mavlink.MAV_CMD_NAV_LAND:
            self._ack(msg, cmd.land(t_us))
        elif c == mavlink.MAV_CMD_DO_REPOSITION:
            target = self._global_point(msg, p)
            if isinstance(target, str):
                return self._deny(msg, f"DO_REPOSITION: {target}")
            yaw = math.pi / 2 - p[3] if math.isfinite(p[3]) else math.nan  # rad, NED -> ENU
            self._ack(msg, cmd.reposition(t_us, target, yaw))
        elif c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._ack(msg, cmd.set_mode(t_us, FlightMode.AUTO_RTL) if ports.profile.multicopter else UNSUPPORTED)
        elif c == mavlink.MAV_CMD_MISSION_START:
            first = int(p[0]) if math.isfinite(p[0]) and p[0] >= 0 else ports.missions.current
            if ports.missions.mission and not ports.missions.set_current(first):
                return self._deny(msg, f"MISSION_START: item {first} out of range")
            result = cmd.set_mode(t_us, FlightMode.AUTO_MISSION) if ports.profile.multicopter else UNSUPPORTED
            self._ack(msg, result)
        elif c == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = int(p[0]) if math.isfinite(p[0]) and 0 <= p[0] < 65536 else -1
            if not ports.missions.set_current(seq):
                return self._deny(msg, f"DO_SET_MISSION_CURRENT: item {seq} out of range")
            ports.jump_to_current()
            self._ack(msg, ACCEPTED)
        elif c == mavlink.MAV_CMD_DO_GRIPPER:
            result, text = ports.gripper.actuate(t_us, p[0], p[1])
            if text is not None:
                out.statustext(mavlink.MAV_SEVERITY_INFO if result == ACCEPTED else mavlink.MAV_SEVERITY_WARNING,
                               text)
            self._ack(msg, result)
        elif c == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._ack(msg, ACCEPTED)
            out.send(autopilot_version(ports.system_id, ports.profile.setpoint_messages))
        elif c == mavlink.MAV_CMD_REQUEST_MESSAGE:
            reply = self._requested(p[0], t_us)
            self._ack(msg, UNSUPPORTED if reply is None else ACCEPTED)
            if reply is not None:
                out.send(reply)
        elif c == mavlink.MAV_CMD_GET_HOME_POSITION:
            self._ack(msg, ACCEPTED)
            out.send(home_position(ports.home, t_us))
        elif c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = math.isfinite(p[0]) and ports.streams.set_interval(int(p[0]), p[1], t_us)
            self._ack(msg, ACCEPTED if ok else UNSUPPORTED)
        elif c == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            interval = ports.streams.interval_of(int(p[0])) if math.isfinite(p[0]) else None
            self._ack(msg, ACCEPTED if interval is not None else UNSUPPORTED)
            if interval is not None:
                out.send(mavlink.MAVLink_message_interval_message(int(p[0]), interval or -1))
        else:  # incl. REQUEST_PROTOCOL_VERSION: pymavlink 2.4.50 has no PROTOCOL_VERSION
            self._ack(msg, UNSUPPORTED)

    def _global_point(self, msg: mavlink.MAVLink_message, p: list[float]):
        """ENU point (NaN: keep that coordinate) of a command's lat/lon/alt, or a problem."""
        home = self._ports.home
        relative = False
        if msg.get_type() == "COMMAND_INT":
            if msg.frame not in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT,
                                 mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                 mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
                return f"frame {msg.frame} unsupported"
            relative = msg.frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                     mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
            lat, lon = p[4] * 1e-7, p[5] * 1e-7
            keep = (msg.x == 0 and msg.y == 0) or msg.x == 2**31 - 1
        else:
            lat, lon = p[4], p[5]
            keep = not (math.isfinite(lat) and math.isfinite(lon)) or (lat == 0.0 and lon == 0.0)
        if not keep and not (abs(lat) <= 90.0 and abs(lon) <= 180.0):
            return "lat/lon out of range"
        alt = p[6]
        if math.isinf(alt):
            return "altitude not finite"
        up = alt if relative else alt - home.alt_m
        if keep:
            return np.array([math.nan, math.nan, up])
        east, north, _ = enu_from_geodetic(lat, lon, home.alt_m, home)
        return np.array([east, north, up])

    def _requested(self, message_id: float, t_us: int) -> mavlink.MAVLink_message | None:
        if not math.isfinite(message_id):
            return None
        mid = int(message_id)
        if mid == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return autopilot_version(self._ports.system_id, self._ports.profile.setpoint_messages)
        for name, stream_id in STREAM_IDS.items():
            if stream_id == mid:
                return self._ports.telemetry(name, t_us)
        return None

    def _set_mode(self, base_mode: int, main: int, sub: int, t_us: int) -> int:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self._out.statustext(mavlink.MAV_SEVERITY_WARNING, "Only PX4 custom modes supported")
            return UNSUPPORTED
        mode = mode_from_px4(main, sub)
        if mode is None:
            self._out.statustext(mavlink.MAV_SEVERITY_WARNING, f"Unknown PX4 mode {main}/{sub}")
            return DENIED
        return self._ports.decisions.set_mode(t_us, mode)

    def set_mode(self, base_mode: int, custom_mode: int, t_us: int) -> None:
        """The deprecated SET_MODE message (MAVProxy): same as DO_SET_MODE, no ACK."""
        main, sub = decode_custom_mode(custom_mode)
        if self._set_mode(int(base_mode), main, sub, t_us) != ACCEPTED:
            self._out.counters.rejected_commands += 1
