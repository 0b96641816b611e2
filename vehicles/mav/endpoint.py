"""VehicleEndpoint: one vehicle's MAVLink 2 codec, looking like a PX4 SITL autopilot.

Pure: bytes in (:meth:`VehicleEndpoint.receive`), frames out (:meth:`drain`), ground truth
in (:meth:`update`), actuator command out (:meth:`active_command`). No sockets, no zenoh,
no clock: every time is the simulated ``t_us`` the caller passes.

The parts, as PX4 splits its autopilot, and the one way data flows through them:
frames are dispatched by message type (:attr:`VehicleEndpoint.handlers`) to handlers that
see only narrow ports: setpoints to :mod:`~vehicles.mav.setpoint_input` (into
:mod:`~vehicles.mav.offboard`), commands to :mod:`~vehicles.mav.handlers` (decided by the
:mod:`~vehicles.mav.commander`), plans to :mod:`~vehicles.mav.mission_protocol` (stored in
the :mod:`~vehicles.mav.navigator`), parameters to the
:class:`~vehicles.mav.params_protocol.ParamService`. The commander's
:class:`~vehicles.mav.control_mode.ControlMode` then selects which setpoint the
controller the vehicle profile chose tracks, giving the :class:`VehicleCommand`.
"""

from __future__ import annotations

import dataclasses
import logging

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.codec import Datagram, MavCodec, new_parser, parse_datagram
from vehicles.mav.commands import TargetAttitude, attitudes_by_message
from vehicles.mav.commander import Commander
from vehicles.mav.config import EndpointConfig
from vehicles.mav.control_mode import Setpoints
from vehicles.mav.dispatch import MessageRouter, RouterPorts
from vehicles.mav.geofence_monitor import GeofenceMonitor
from vehicles.mav.gripper import Gripper
from vehicles.mav.handlers import CommandHandlers, CommandPorts
from vehicles.mav.mission_protocol import FENCE, MissionProtocol
from vehicles.mav.navigator import Navigator
from vehicles.mav.offboard import OffboardSetpoints
from vehicles.mav.outbox import STATUSTEXT_CHUNK, EndpointCounters, statustext_messages
from vehicles.mav.params_protocol import ParamService, ParamTable
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.setpoint_input import SetpointInput
from vehicles.mav.signing import advance_timestamp, enable_outgoing, require_signatures
from vehicles.mav.streams import StreamScheduler
from vehicles.mav.telemetry_streams import TelemetryStreams
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

logger = logging.getLogger(__name__)
SOURCES = ("bus", "udp")
MISSION_CURRENT_INTERVAL_US = 1_000_000  # PX4 streams MISSION_CURRENT at 1 Hz


class VehicleEndpoint:
    """MAVLink endpoint of vehicle ``config.system_id`` (see docs/mavlink.md).

    Parameters
    ----------
    config : EndpointConfig
        Ids, vehicle profile, home, stream rates, parameter table, signing.
    gripper : bool
        Whether the vehicle has a cargo hook (MAV_CMD_DO_GRIPPER; :attr:`gripper`).

    Attributes
    ----------
    commander : Commander
        Armed, mode and failsafe decisions.
    navigator : Navigator
        The plans, the current item, the hold, Mission and Return references.
    controller : VehicleController
        The profile's controller.
    handlers : dict
        MAVLink message type -> handler ``(msg, t_us) -> bool`` (handled).
    gripper : Gripper
        The cargo hook; its ``released`` tells the vehicle's physics to let the load go.
    """

    def __init__(self, config: EndpointConfig, gripper: bool = False) -> None:
        self.config = config
        self.counters = EndpointCounters()
        self.params = ParamTable(config.params)
        self._events: list[tuple[int, str]] = []  # (MAV_SEVERITY, text), in the order decided
        self.offboard = OffboardSetpoints()
        self.navigator = Navigator(self.params.value_or, config.home, self._events)
        self.commander = Commander(config.profile, self.params, self.offboard, self.navigator, self._events)
        self.controller = config.profile.controller(self.params.value_or, config.gravity_mps2)
        self.gripper = Gripper(gripper)
        self.geofence = GeofenceMonitor(self.commander, config.home)
        self.commander.arming_checks.append(self.geofence.arming_refusal)
        self.commander.mission_checks.append(self.geofence.mission_refusal)
        self.missions = MissionProtocol(self.navigator, self.send, self.statustext, self._mission_changed,
                                        self._plan_changed)
        self._statustext_id = 0
        self._mission_current_due_us = 0
        self.streams = StreamScheduler(config.stream_rates_hz)
        self._codec = MavCodec(config.system_id, config.component_id)
        if config.signing.sign_outgoing:
            enable_outgoing(self._codec.mav, config.signing)
        self._parsers = {source: new_parser() for source in SOURCES}
        if config.signing.required:
            require_signatures(self._parsers["udp"], config.signing)
        self._unchecked_parser = new_parser()  # frames a signature-checking source for the tlog
        setpoints = self._setpoint_input = SetpointInput(config.profile, self.params, config.home, self.offboard,
                                                         lambda: self.commander.snapshot, self)
        commands = CommandHandlers(CommandPorts(
            self, self.commander, self.missions, self.jump_to_current, self.streams, self.stream_message,
            config.profile, config.home, config.system_id, self.gripper))
        self._telemetry = TelemetryStreams(config, self.commander, self.geofence, self._vehicle_command)
        self._router = MessageRouter(RouterPorts(
            self, config.system_id, config.component_id, commands, setpoints, self.missions,
            ParamService(self.params, self), self.jump_to_current))
        self.handlers = self._router.handlers
        self._t_us = 0
        self._failsafe_seen = False

    @property
    def system_id(self) -> int:
        """MAVLink system id of this vehicle."""
        return self.config.system_id

    # --- frames out -----------------------------------------------------------------
    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Pack ``msg`` (sequence number, optional signature) into the outbox."""
        if self.config.signing.sign_outgoing:
            advance_timestamp(self._codec.mav, self.config.epoch_us, self._t_us)
        self._codec.send(msg)
        self.counters.frames_sent += 1

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (:func:`~vehicles.mav.outbox.statustext_messages`)."""
        logger.info("sys %d statustext %d: %s", self.system_id, severity, text)
        if len(text.encode("ascii", "replace")) > STATUSTEXT_CHUNK:
            self._statustext_id = self._statustext_id % 65535 + 1
        for msg in statustext_messages(severity, text, self._statustext_id):
            self.send(msg)

    def drain(self) -> list[bytes]:
        """Frames produced since the last call, one complete MAVLink 2 frame each."""
        return self._codec.take()

    # --- time and state -------------------------------------------------------------
    def _advance(self, t_us: int) -> int:
        t_us = int(t_us)
        if t_us < self._t_us:
            logger.warning("sim time went back from %d to %d us; holding", self._t_us, t_us)
            t_us = self._t_us
        self._t_us = t_us
        return t_us

    def _flush_events(self) -> None:
        cmd, nav = self.commander, self.navigator
        if cmd.failsafe and not self._failsafe_seen:
            self.counters.failsafes += 1
        self._failsafe_seen = cmd.failsafe
        events = list(self._events)
        self._events.clear()
        for severity, text in events:
            self.statustext(severity, text)
        for seq in nav.reached:
            self.send(mavlink.MAVLink_mission_item_reached_message(seq))
        nav.reached.clear()
        if nav.current_changed:
            nav.current_changed = False
            self.send(self._mission_current())

    def _mission_changed(self) -> None:
        if self.commander.mode is FlightMode.AUTO_MISSION:
            self.commander.set_mode(self._t_us, FlightMode.AUTO_LOITER)

    def _plan_changed(self, mission_type: int) -> None:
        if mission_type == FENCE:
            self.geofence.set_plan(self.navigator.plans[FENCE])

    def _mission_current(self) -> mavlink.MAVLink_message:
        cmd = self.commander
        state = None
        if self.navigator.mission and cmd.mode is FlightMode.AUTO_MISSION and cmd.armed:
            state = (mavlink.MISSION_STATE_COMPLETE if self.navigator.finished
                     else mavlink.MISSION_STATE_ACTIVE)
        return self.missions.current_message(state)

    def jump_to_current(self) -> None:
        """After the current mission item changed: in a mission in flight, go there."""
        cmd, nav = self.commander, self.navigator
        if cmd.mode is FlightMode.AUTO_MISSION and cmd.armed and nav.snapshot is not None:
            nav.start_mission(nav.mission, nav.current, nav.snapshot)

    def update(self, t_us: int, snapshot: VehicleSnapshot) -> None:
        """Advance to ``t_us`` with the newest ground truth and queue the due telemetry."""
        t_us = self._advance(t_us)
        cmd = self.commander
        takeoff_reached = self.navigator.update(t_us, snapshot, cmd.mode, cmd.armed)
        cmd.observe(t_us, snapshot, takeoff_reached)
        self.geofence.update(t_us, snapshot)
        self.missions.tick(t_us)
        self._flush_events()
        for name in self.streams.due(t_us):
            self.send(self.stream_message(name, t_us))
        # PX4 streams MISSION_CURRENT at 1 Hz; here only while a mission is stored
        if self.navigator.mission and t_us >= self._mission_current_due_us:
            self._mission_current_due_us = t_us + MISSION_CURRENT_INTERVAL_US
            self.send(self._mission_current())

    def active_command(self, t_us: int) -> VehicleCommand:
        """Command for the physics at ``t_us`` (runs the failsafe timer first)."""
        t_us = self._advance(t_us)
        command = self._vehicle_command(t_us)
        self._flush_events()
        return command

    def _vehicle_command(self, t_us: int) -> VehicleCommand:
        """The commander decides; the profile's controller tracks what the decision selects."""
        nav = self.navigator
        control = self.commander.control_mode(t_us)
        setpoints = Setpoints(self.offboard, nav.hold_target(), nav.nav_target)
        return self.controller.command(t_us, control, setpoints, self.commander.snapshot)
    def stream_message(self, name: str, t_us: int) -> mavlink.MAVLink_message:
        """The telemetry message ``name`` (a STREAM_NAMES entry) at ``t_us``."""
        return self._telemetry.message(name, t_us)
    # --- frames in ------------------------------------------------------------------
    def receive(self, data: bytes, t_us: int, source: str) -> bool:
        """Consume one datagram / bus sample of MAVLink bytes; never raises on bad data.

        Parameters
        ----------
        data : bytes
            Zero or more complete frames (a trailing partial frame is dropped, counted as
            truncated: UDP datagrams and bus samples carry whole frames).
        t_us : int
            Sim time of arrival, us.
        source : str
            "bus" (trusted) or "udp" (ground tools; signature checked when required).

        Returns
        -------
        bool
            Whether ``data`` held an authentic frame: a known message with a good CRC,
            and where this source requires signatures, validly signed (a HEARTBEAT let
            through unsigned does not count). The UDP link admits a sender only on this.
        """
        return self._consume(data, t_us, source)[0]

    def receive_logged(self, data: bytes, t_us: int, source: str) -> tuple[bool, list[bytes]]:
        """:meth:`receive`, and the frames of ``data`` as received for the tlog.

        The frames are every one with a good CRC, signature included, signed or not (the
        tlog shows what arrived, not what was accepted). They come from the parse that
        :meth:`receive` made, so each frame is decoded once; only a source that checks
        signatures is framed again without the check, since it turns a refused frame into
        BAD_DATA.
        """
        authentic, messages = self._consume(data, t_us, source)
        return authentic, self.logged_frames(data, source, messages)

    def logged_frames(self, data: bytes, source: str, messages: list[mavlink.MAVLink_message]) -> list[bytes]:
        """The frames of ``data`` for the tlog (:meth:`receive_logged`), from its :meth:`parse`."""
        if self._parsers[source].signing.secret_key is not None:
            messages = parse_datagram(self._unchecked_parser, data).messages
        return [bytes(m.get_msgbuf()) for m in messages if m.get_type() != "BAD_DATA"]

    def parse(self, data: bytes, source: str) -> Datagram:
        """The frames of ``data`` from ``source``, parsed but not yet handled (:meth:`consume`)."""
        if source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, not {source!r}")
        return parse_datagram(self._parsers[source], data)

    def consume(self, datagram: Datagram, t_us: int, source: str,
                attitudes: dict[int, TargetAttitude] | None = None) -> bool:
        """Dispatch the messages of a :meth:`parse`; whether one was authentic.

        ``attitudes``: the :func:`~vehicles.mav.commands.target_attitudes` of its
        SET_ATTITUDE_TARGET messages by ``id`` of the message, where a batch of vehicles
        computed them at once (None: here, for this datagram's).
        """
        t_us = self._advance(t_us)
        messages, truncated, failed = datagram
        self.counters.internal_errors += failed
        self.counters.truncated += truncated
        signed_only = source == "udp" and self.config.signing.required
        authentic = False
        if attitudes is None:
            attitudes = attitudes_by_message(messages)
        self._setpoint_input.prepare(attitudes)
        try:
            for msg in messages:
                kind = msg.get_type()
                if kind != "BAD_DATA" and not kind.startswith("UNKNOWN"):
                    authentic = authentic or msg.get_signed() or not signed_only
                self._router.dispatch(msg, t_us)
        finally:
            self._setpoint_input.prepare({})
        self._flush_events()
        return authentic

    def _consume(self, data: bytes, t_us: int, source: str) -> tuple[bool, list[mavlink.MAVLink_message]]:
        """Parse ``data`` and dispatch its messages; whether one was authentic, and the messages."""
        datagram = self.parse(data, source)
        return self.consume(datagram, t_us, source), datagram.messages

    def counters_dict(self) -> dict[str, int]:
        """Counters as a plain dict (summary.json)."""
        return dataclasses.asdict(self.counters)
