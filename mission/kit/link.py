"""A mission's MAVLink link to one vehicle: client, arm/OFFBOARD handshake, frame pump.

:class:`OffboardLink` holds the one :class:`vehicles.mav.client.VehicleClient` of a
vehicle and its :class:`vehicles.mav.client.OffboardHandshake` (arm, then OFFBOARD, each
tracked to its COMMAND_ACK), and declares the bus keys it uses through the participant
SDK: it publishes ``mav/<sysid>/in`` and subscribes to ``mav/<sysid>/out`` (raw frames).
Bound to a :class:`bridge.participant.ParticipantContext` it pumps the frames itself
(:meth:`receive_from` an inbox, :meth:`send`); without one it is transport-free
(:meth:`receive` frames, :meth:`take_frames`), which the flight classes and the tests use.

Usage in a participant::

    self.link = OffboardLink(p.system_id, context)
    self.publishes, self.subscribes = self.link.publishes, {**self.link.subscribes, ...}
    def step(self, info, inbox):
        self.link.receive_from(inbox, info.t_us)
        self.link.mav.attitude_setpoint(info.t_us, 0.0, 0.0, None, 0.0, hover)
        offboard = self.link.advance()
        self.link.send()

A mission's own MAVLink system id is :data:`MISSION_SYSID` unless it says otherwise.
"""

from __future__ import annotations

from collections.abc import Collection

from pymavlink.dialects.v20 import common as mavlink

from bridge.inbox import Inbox
from bridge.participant import ParticipantContext
from vehicles.mav.client import OffboardHandshake, VehicleClient

MISSION_SYSID = 190
"""MAVLink system id of a mission (PX4's companion-computer range)."""


class OffboardLink:
    """One vehicle's MAVLink client with its offboard handshake (module docstring).

    Parameters
    ----------
    target_system : int
        MAVLink system id of the vehicle.
    context : ParticipantContext, optional
        The participant whose bus the frames go over (needed by :meth:`send` only).
    system_id, component_id : int, optional
        The mission's own MAVLink ids (default :data:`MISSION_SYSID`, an onboard computer).
    telemetry : collection of type, optional
        The telemetry values the mission reads (:class:`vehicles.mav.client.VehicleClient`'s
        ``telemetry``: ``Imu``, ``LocalPosition``, ``Attitude``, ``Battery``). Default none:
        the flight kit acts on HEARTBEAT and COMMAND_ACK, which are always decoded, and the
        frames of the other streams are skipped by their header, never decoded.
    """

    def __init__(self, target_system: int, context: ParticipantContext | None = None,
                 system_id: int = MISSION_SYSID, component_id: int | None = None,
                 telemetry: Collection[type] = ()) -> None:
        ids = {"system_id": system_id} | ({} if component_id is None else {"component_id": component_id})
        self.mav = VehicleClient(target_system, telemetry=telemetry, **ids)
        self.handshake = OffboardHandshake(self.mav)
        self.context = context
        self.in_key, self.out_key = self.mav.in_key, self.mav.out_key

    @property
    def publishes(self) -> tuple[str, ...]:
        """The keys the link publishes on (the SDK's ``publishes``)."""
        return (self.in_key,)

    @property
    def subscribes(self) -> dict:
        """The keys the link reads, raw frames (the SDK's ``subscribes``)."""
        return {self.out_key: None}

    def receive(self, frames: bytes, t_us: int) -> list:
        """Take the vehicle's frames of this step (every step); the telemetry decoded."""
        return self.mav.receive(frames, t_us)

    def receive_from(self, inbox: Inbox, t_us: int) -> list:
        """:meth:`receive` what ``inbox`` holds on the vehicle's ``out`` key."""
        return self.mav.receive(inbox.payload(self.out_key), t_us)

    def advance(self) -> bool:
        """Issue the handshake's next command; True from the step OFFBOARD was accepted.

        Call it after the step's setpoint is queued or before, as the mission always does:
        the order decides the order of the frames on the bus.
        """
        return self.handshake.advance()

    @property
    def armed_ack(self) -> bool:
        """Whether the vehicle accepted the (latest) arm command."""
        return self._accepted(mavlink.MAV_CMD_COMPONENT_ARM_DISARM)

    @property
    def offboard_ack(self) -> bool:
        """Whether the vehicle accepted the (latest) mode switch."""
        return self._accepted(mavlink.MAV_CMD_DO_SET_MODE)

    def _accepted(self, command: int) -> bool:
        result = self.mav.last(command)
        return result is not None and result.accepted

    @property
    def refused(self) -> list[str]:
        """Every command the vehicle refused, as ``"command C result R"``."""
        return self.handshake.refused

    def take_frames(self) -> bytes:
        """The frames queued since the last call (to publish on ``in_key``)."""
        return self.mav.take_frames()

    def send(self, frames: bytes | None = None) -> None:
        """Publish ``frames`` (default: the queued ones) through the context; nothing if empty."""
        frames = self.mav.take_frames() if frames is None else frames
        if frames:
            self.context.publish(self.in_key, frames)
