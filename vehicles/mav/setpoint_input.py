"""Offboard setpoint messages in: decoded, validated, merged into the vehicle's setpoints.

SET_ATTITUDE_TARGET and SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT are decoded by
:mod:`vehicles.mav.commands` against the live limits (MPC_TILTMAX_AIR, MC_*RATE_MAX,
GND_MAX_ACC, GND_MAX_YAWRATE) and handed to :class:`~vehicles.mav.offboard.OffboardSetpoints`;
a message the vehicle kind does not take, or one out of bounds, is refused with a
STATUSTEXT naming why.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import heading_from_quaternion
from vehicles.mav.commands import (TargetAttitude, decode_position_target, decode_rover_position_target,
                                   decode_set_attitude_target)
from vehicles.mav.config import HomeConfig
from vehicles.mav.offboard import OffboardSetpoints
from vehicles.mav.outbox import Outbox
from vehicles.mav.params_protocol import ParamTable
from vehicles.mav.profile import VehicleProfile
from vehicles.mav.telemetry import enu_from_geodetic
from vehicles.mav.types import VehicleSnapshot

SETPOINT_NAMES = {"SET_ATTITUDE_TARGET": "SET_ATT_TARGET", "SET_POSITION_TARGET_LOCAL_NED": "SET_POS_TARGET",
                  "SET_POSITION_TARGET_GLOBAL_INT": "SET_POS_TARGET_GLOBAL"}
"""The offboard setpoint messages, and the short names their refusals use."""


class SetpointInput:
    """Takes one vehicle's offboard setpoint messages.

    Parameters
    ----------
    profile : VehicleProfile
        Which setpoint messages the kind takes, whether it flies.
    params : ParamTable
        Live limits.
    home : HomeConfig
        Origin of global setpoints.
    setpoints : OffboardSetpoints
        Where accepted setpoints go.
    snapshot : callable
        The newest ground truth (or None): the heading body-frame setpoints turn with.
    outbox : Outbox
        Refusals (STATUSTEXT, counter).
    """

    def __init__(self, profile: VehicleProfile, params: ParamTable, home: HomeConfig,
                 setpoints: OffboardSetpoints, snapshot: Callable[[], VehicleSnapshot | None],
                 outbox: Outbox) -> None:
        self._profile, self._params, self._home = profile, params, home
        self._setpoints, self._snapshot, self._out = setpoints, snapshot, outbox
        self._attitudes: dict[int, TargetAttitude] = {}

    def prepare(self, attitudes: dict[int, TargetAttitude]) -> None:
        """The :func:`~vehicles.mav.commands.target_attitudes` of the SET_ATTITUDE_TARGET
        messages about to be handled, by ``id`` of the message (a vehicle participant computes
        them for all its vehicles at once); replaces the previous ones (the endpoint clears
        them once its messages are handled: an id is only unique while its message lives)."""
        self._attitudes = attitudes

    def handle(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        """Take one setpoint message addressed to this vehicle; whether it was accepted."""
        kind = msg.get_type()
        taken = self._profile.setpoint_messages
        if kind not in taken:
            return self._refuse(SETPOINT_NAMES[kind], f"use {SETPOINT_NAMES[taken[0]]}")
        if kind == "SET_ATTITUDE_TARGET":
            return self._attitude(msg, t_us)
        return self._position(msg, t_us)

    def _refuse(self, name: str, reason: str) -> bool:
        self._out.counters.rejected_setpoints += 1
        self._out.statustext(mavlink.MAV_SEVERITY_WARNING, f"{name} refused: {reason}")
        return False

    def _attitude(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        p = self._params.get
        rp_max = min(p("MC_ROLLRATE_MAX"), p("MC_PITCHRATE_MAX"))
        result = decode_set_attitude_target(msg, math.radians(p("MPC_TILTMAX_AIR")),
                                            math.radians(p("MC_YAWRATE_MAX")), math.radians(rp_max),
                                            self._attitudes.pop(id(msg), None))
        if isinstance(result, str):
            return self._refuse("SET_ATT_TARGET", result)
        self._setpoints.accept_attitude(t_us, result)
        return True

    def _position(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        snap = self._snapshot()
        heading = 0.0 if snap is None else heading_from_quaternion(snap.attitude_q)
        p = self._params.get
        if self._profile.multicopter:
            home = self._home

            def position_of(lat: float, lon: float, alt: float, relative: bool):
                return enu_from_geodetic(lat, lon, alt + home.alt_m if relative else alt, home)

            result = decode_position_target(msg, heading, position_of)
            if isinstance(result, str):
                return self._refuse(SETPOINT_NAMES[msg.get_type()], result)
            self._setpoints.accept_position(t_us, result)
            return True
        result = decode_rover_position_target(msg, heading, p("GND_MAX_ACC"), math.radians(p("GND_MAX_YAWRATE")))
        if isinstance(result, str):
            return self._refuse("SET_POS_TARGET", result)
        self._setpoints.accept_rover(t_us, result)
        return True
