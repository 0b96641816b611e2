"""A tiny bus mission: arm one quadrotor over ``mav/<sysid>/in`` and get it airborne.

Two methods, chosen by the ``method`` parameter:

``"takeoff"`` (default)
    At ``arm_at_s`` send MAV_CMD_COMPONENT_ARM_DISARM, one step later MAV_CMD_NAV_TAKEOFF
    as COMMAND_INT in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (z = ``altitude_m`` above home);
    the vehicle climbs in AUTO_TAKEOFF
    and then holds in AUTO_LOITER ("Hold"). Nothing more is sent.
``"offboard"``
    Stream SET_ATTITUDE_TARGET (level, zero yaw rate, normalized ``thrust``) every step
    from t = 0 until ``stream_until_s``, arm at ``arm_at_s`` and switch to OFFBOARD
    (MAV_CMD_DO_SET_MODE, base 1, main 6) one step later. When the stream stops the
    vehicle's setpoint-loss failsafe (COM_OF_LOSS_T of simulated time) takes over.

Scenario parameters: ``system_id`` (1), ``method``, ``arm_at_s`` (0.5), ``altitude_m``
(1.0), ``thrust`` (0.4), ``stream_until_s`` (2.0).
This participant is trusted bus traffic (no signing), like a companion computer.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from pymavlink.dialects.v20 import common as mavlink

from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.keys import mav_in, mav_out

log = logging.getLogger(__name__)
METHODS = ("takeoff", "offboard")
MISSION_SYSID = 190  # PX4's default companion-computer system id range
LEVEL_Q = (1.0, 0.0, 0.0, 0.0)


class _Sink:
    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, data: bytes) -> None:
        self.data += data


class TakeoffHold:
    """The mission participant (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = dict(context.params)
        self.context = context
        self.system_id = int(p.get("system_id", 1))
        self.method = str(p.get("method", "takeoff"))
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {self.method!r}")
        self.arm_us = round(float(p.get("arm_at_s", 0.5)) * 1e6)
        self.altitude_m = float(p.get("altitude_m", 1.0))
        self.thrust = float(p.get("thrust", 0.4))
        self.stream_until_us = round(float(p.get("stream_until_s", 2.0)) * 1e6)
        self._sink = _Sink()
        self._mav = mavlink.MAVLink(self._sink, MISSION_SYSID, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
        self._parser = mavlink.MAVLink(None, 0, 0)
        self._parser.robust_parsing = True
        self.publishes = [mav_in(self.system_id)]
        self.subscribes = [mav_out(self.system_id)]
        self.acks: dict[int, int] = {}
        self.sent_setpoints = 0
        self.last_setpoint_us = -1

    def _command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self._mav.command_long_send(self.system_id, 1, command, 0, *p)

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        for message in inbox:
            for msg in self._parser.parse_buffer(message.payload) or []:
                if msg.get_type() == "COMMAND_ACK" and msg.target_system == MISSION_SYSID:
                    self.acks[int(msg.command)] = int(msg.result)
        t, dt = info.t_us, info.dt_us
        if self.method == "offboard" and t < self.stream_until_us:
            self._mav.set_attitude_target_send(
                0, self.system_id, 1, 0b00000011, LEVEL_Q, 0.0, 0.0, 0.0, self.thrust)
            self.sent_setpoints += 1
            self.last_setpoint_us = t
        if t == self.arm_us:
            self._command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        elif t == self.arm_us + dt:
            if self.method == "takeoff":
                self._mav.command_int_send(
                    self.system_id, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                    mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, float("nan"), 0, 0,
                    self.altitude_m)
            else:
                self._command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, 6.0)
        if self._sink.data:
            self.context.publish(mav_in(self.system_id), bytes(self._sink.data))
            self._sink.data.clear()

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        return {
            "method": self.method,
            "acks": {str(k): v for k, v in sorted(self.acks.items())},
            "setpoints_sent": self.sent_setpoints,
            "last_setpoint_s": self.last_setpoint_us / 1e6,
        }

    def close(self) -> None:
        pass


def create(context: ParticipantContext) -> TakeoffHold:
    return TakeoffHold(context)
