"""COMMAND_LONG/COMMAND_INT, mode and parameter-protocol handlers of a VehicleEndpoint."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import telemetry
from vehicles.mav.params_protocol import decode_param_value, param_id_text
from vehicles.mav.px4_modes import FlightMode, decode_custom_mode, mode_from_px4
from vehicles.mav.streams import STREAM_IDS

if TYPE_CHECKING:
    from vehicles.mav.endpoint import VehicleEndpoint

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
FORCE_MAGIC = 21196  # param2 of ARM_DISARM that forces arming/disarming (PX4, ArduPilot)


def _command_params(msg: mavlink.MAVLink_message) -> list[float]:
    """param1..param7 of COMMAND_LONG, or of COMMAND_INT (x, y as floats; z)."""
    if msg.get_type() == "COMMAND_LONG":
        return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                msg.param7]
    return [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z]


class CommandHandlers:
    """Stateless helpers acting on one endpoint (sends ACKs, STATUSTEXT, PARAM_VALUE)."""

    def __init__(self, endpoint: "VehicleEndpoint") -> None:
        self._ep = endpoint

    def _ack(self, msg: mavlink.MAVLink_message, result: int) -> None:
        if result != ACCEPTED:
            self._ep.counters.rejected_commands += 1
        self._ep.send(mavlink.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _deny(self, msg: mavlink.MAVLink_message, text: str) -> None:
        self._ep.statustext(mavlink.MAV_SEVERITY_WARNING, text)
        self._ack(msg, DENIED)

    def command(self, msg: mavlink.MAVLink_message, t_us: int) -> None:
        """Execute a COMMAND_LONG/COMMAND_INT and ACK it (every one gets an ACK)."""
        ep, cmd = self._ep, self._ep.commander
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
                up = alt - ep.config.home.alt_m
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
            self._ack(msg, cmd.set_mode(t_us, FlightMode.AUTO_RTL) if cmd.profile.multicopter else UNSUPPORTED)
        elif c == mavlink.MAV_CMD_MISSION_START:
            first = int(p[0]) if math.isfinite(p[0]) and p[0] >= 0 else ep.missions.current
            if ep.missions.mission and not ep.missions.set_current(first):
                return self._deny(msg, f"MISSION_START: item {first} out of range")
            cmd.mission_current = ep.missions.current
            result = cmd.set_mode(t_us, FlightMode.AUTO_MISSION) if cmd.profile.multicopter else UNSUPPORTED
            self._ack(msg, result)
        elif c == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = int(p[0]) if math.isfinite(p[0]) and 0 <= p[0] < 65536 else -1
            if not ep.missions.set_current(seq):
                return self._deny(msg, f"DO_SET_MISSION_CURRENT: item {seq} out of range")
            ep.mission_set_current()
            self._ack(msg, ACCEPTED)
        elif c == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._ack(msg, ACCEPTED)
            ep.send(telemetry.autopilot_version(ep.system_id, ep.config.profile.setpoint_messages))
        elif c == mavlink.MAV_CMD_REQUEST_MESSAGE:
            reply = self._requested(p[0], t_us)
            self._ack(msg, UNSUPPORTED if reply is None else ACCEPTED)
            if reply is not None:
                ep.send(reply)
        elif c == mavlink.MAV_CMD_GET_HOME_POSITION:
            self._ack(msg, ACCEPTED)
            ep.send(telemetry.home_position(ep.config.home, t_us))
        elif c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = math.isfinite(p[0]) and ep.streams.set_interval(int(p[0]), p[1], t_us)
            self._ack(msg, ACCEPTED if ok else UNSUPPORTED)
        elif c == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            interval = ep.streams.interval_of(int(p[0])) if math.isfinite(p[0]) else None
            self._ack(msg, ACCEPTED if interval is not None else UNSUPPORTED)
            if interval is not None:
                ep.send(mavlink.MAVLink_message_interval_message(int(p[0]), interval or -1))
        else:  # incl. REQUEST_PROTOCOL_VERSION: pymavlink 2.4.50 has no PROTOCOL_VERSION
            self._ack(msg, UNSUPPORTED)

    def _global_point(self, msg: mavlink.MAVLink_message, p: list[float]):
        """ENU point (NaN: keep that coordinate) of a command's lat/lon/alt, or a problem."""
        home = self._ep.config.home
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
        east, north, _ = telemetry.enu_from_geodetic(lat, lon, home.alt_m, home)
        return np.array([east, north, up])

    def _requested(self, message_id: float, t_us: int) -> mavlink.MAVLink_message | None:
        if not math.isfinite(message_id):
            return None
        mid = int(message_id)
        if mid == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return telemetry.autopilot_version(self._ep.system_id, self._ep.config.profile.setpoint_messages)
        for name, stream_id in STREAM_IDS.items():
            if stream_id == mid:
                return self._ep.stream_message(name, t_us)
        return None

    def _set_mode(self, base_mode: int, main: int, sub: int, t_us: int) -> int:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self._ep.statustext(mavlink.MAV_SEVERITY_WARNING, "Only PX4 custom modes supported")
            return UNSUPPORTED
        mode = mode_from_px4(main, sub)
        if mode is None:
            self._ep.statustext(mavlink.MAV_SEVERITY_WARNING, f"Unknown PX4 mode {main}/{sub}")
            return DENIED
        return self._ep.commander.set_mode(t_us, mode)

    def set_mode(self, base_mode: int, custom_mode: int, t_us: int) -> None:
        """The deprecated SET_MODE message (MAVProxy): same as DO_SET_MODE, no ACK."""
        main, sub = decode_custom_mode(custom_mode)
        if self._set_mode(int(base_mode), main, sub, t_us) != ACCEPTED:
            self._ep.counters.rejected_commands += 1

    def param_or_mission(self, msg: mavlink.MAVLink_message, kind: str) -> None:
        """PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET."""
        ep, params = self._ep, self._ep.params
        if kind == "PARAM_REQUEST_LIST":
            for name in params.names:
                ep.send(params.value_message(name))
        elif kind == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                if msg.param_index < len(params):
                    ep.send(params.value_message(params.names[msg.param_index]))
                return
            name = param_id_text(msg.param_id)
            if name in params:
                ep.send(params.value_message(name))
        elif kind == "PARAM_SET":
            self._param_set(msg)

    def _param_set(self, msg: mavlink.MAVLink_message) -> None:
        ep, params = self._ep, self._ep.params
        name = param_id_text(msg.param_id)
        if name not in params:
            ep.counters.rejected_params += 1
            ep.statustext(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET: unknown {name}")
            return
        spec = params.spec(name)
        try:
            value = decode_param_value(msg.param_value, spec.type)
        except (OverflowError, ValueError, TypeError):
            value = math.nan
        problem = params.set(name, value)
        if problem is not None:
            ep.counters.rejected_params += 1
            ep.statustext(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET refused: {problem}")
        ep.send(params.value_message(name))  # echo: the new value, or the unchanged one
