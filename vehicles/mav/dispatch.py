"""The message-type table of a vehicle endpoint: each MAVLink message to its one handler.

:class:`MessageRouter` maps a message type (``msg.get_type()``) to the handler that takes
it, checks that the message is addressed to this vehicle (as PX4 does per message) and
counts what came and what was handled (:class:`~vehicles.mav.outbox.EndpointCounters`).
It sees only :class:`RouterPorts`: the outbox, the ids and the handlers themselves.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.handlers import CommandHandlers
from vehicles.mav.link_replies import ftp_nak, ping_reply, timesync_reply
from vehicles.mav.outbox import Outbox
from vehicles.mav.params_protocol import ParamService
from vehicles.mav.setpoint_input import SETPOINT_NAMES, SetpointInput

logger = logging.getLogger(__name__)
MISSION_MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                    "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL",
                    "MISSION_SET_CURRENT")
PARAM_MESSAGES = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")
BROADCAST_COMMANDS = (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION)
Handler = Callable[[mavlink.MAVLink_message, int], bool]
"""``handler(msg, t_us)``: whether the message was handled."""


class MissionService(Protocol):
    """The mission protocol's entry point."""

    def handle(self, msg: mavlink.MAVLink_message, kind: str, t_us: int) -> None: ...


@dataclasses.dataclass(frozen=True)
class RouterPorts:
    """What the router hands messages to.

    outbox : replies and counters; system_id, component_id : this vehicle's ids;
    commands, setpoints, missions, params : the handlers; jump_to_current : called after
    MISSION_SET_CURRENT (in a mission in flight, go to the new current item).
    """

    outbox: Outbox
    system_id: int
    component_id: int
    commands: CommandHandlers
    setpoints: SetpointInput
    missions: MissionService
    params: ParamService
    jump_to_current: Callable[[], None]


class MessageRouter:
    """Dispatches one vehicle's incoming messages through :attr:`handlers`.

    Parameters
    ----------
    ports : RouterPorts

    Attributes
    ----------
    handlers : dict
        MAVLink message type -> :data:`Handler`; a type not in it is received, not handled.
    """

    def __init__(self, ports: RouterPorts) -> None:
        self._ports = ports
        self._out = ports.outbox
        self.handlers: dict[str, Handler] = {
            "COMMAND_LONG": self._command, "COMMAND_INT": self._command, "SET_MODE": self._set_mode,
            **dict.fromkeys(SETPOINT_NAMES, self._setpoint), **dict.fromkeys(MISSION_MESSAGES, self._mission),
            **dict.fromkeys(PARAM_MESSAGES, self._param), "FILE_TRANSFER_PROTOCOL": self._ftp,
            "PING": self._ping, "TIMESYNC": self._timesync, "HEARTBEAT": lambda msg, t_us: True}

    def dispatch(self, msg: mavlink.MAVLink_message, t_us: int) -> None:
        """Count ``msg`` and run the handler its type maps to (a failing handler is counted, not raised)."""
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self._count_bad(msg)
            return
        self._out.counters.frames_received += 1
        if kind.startswith("UNKNOWN"):
            self._out.counters.unknown_messages += 1
            return
        handler = self.handlers.get(kind)
        if handler is None:
            return
        try:
            handled = handler(msg, t_us)
        except Exception:  # a handler bug must not take the vehicle down
            logger.exception("handler failure on %s", kind)
            self._out.counters.internal_errors += 1
            return
        if handled:
            self._out.counters.frames_handled += 1

    def _count_bad(self, msg: mavlink.MAVLink_message) -> None:
        reason = str(getattr(msg, "reason", ""))
        if "CRC" in reason:
            self._out.counters.bad_crc += 1
        elif "signature" in reason:
            data = bytes(msg.data)
            signed = len(data) > 2 and data[0] == 0xFD and data[2] & 0x01
            if signed:
                self._out.counters.bad_signature_refused += 1
            else:
                self._out.counters.unsigned_refused += 1
        else:
            self._out.counters.bad_frames += 1

    def _targets_me(self, msg: mavlink.MAVLink_message, broadcast_ok: bool) -> bool:
        system_ok = msg.target_system == self._ports.system_id or (broadcast_ok and msg.target_system == 0)
        ok = system_ok and msg.target_component in (0, self._ports.component_id)
        if not ok:
            self._out.counters.other_target += 1
        return ok

    def _system_targeted(self, msg: mavlink.MAVLink_message, broadcast_ok: bool) -> bool:
        ok = msg.target_system == self._ports.system_id or (broadcast_ok and msg.target_system == 0)
        if not ok:
            self._out.counters.other_target += 1
        return ok

    # --- the message-type table's handlers ------------------------------------------
    def _command(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        if not self._targets_me(msg, msg.command in BROADCAST_COMMANDS):
            return False
        self._ports.commands.command(msg, t_us)
        return True

    def _set_mode(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        if not self._system_targeted(msg, False):
            return False
        self._ports.commands.set_mode(msg.base_mode, msg.custom_mode, t_us)
        return True

    def _setpoint(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        return self._targets_me(msg, True) and self._ports.setpoints.handle(msg, t_us)

    def _mission(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        if not self._targets_me(msg, False):
            return False
        kind = msg.get_type()
        self._ports.missions.handle(msg, kind, t_us)
        if kind == "MISSION_SET_CURRENT":
            self._ports.jump_to_current()
        return True

    def _param(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        if not self._targets_me(msg, False):
            return False
        self._ports.params.handle(msg)
        return True

    def _ftp(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        if not self._system_targeted(msg, True):
            return False
        self._out.send(ftp_nak(msg))
        return True

    def _ping(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        reply = ping_reply(msg)
        if reply is not None:
            self._out.send(reply)
        return True

    def _timesync(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        reply = timesync_reply(msg, t_us)
        if reply is not None:
            self._out.send(reply)
        return True
