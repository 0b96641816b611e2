"""VehicleEndpoint: one vehicle's MAVLink 2 codec, looking like a PX4 SITL autopilot.

Pure: bytes in (:meth:`VehicleEndpoint.receive`), frames out (:meth:`drain`), ground truth
in (:meth:`update`), actuator command out (:meth:`active_command`). No sockets, no zenoh,
no clock: every time is the simulated ``t_us`` the caller passes.
"""

from __future__ import annotations

import dataclasses
import logging
import math

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import telemetry
from vehicles.mav.codec import MavCodec, new_parser, parse_datagram
from vehicles.mav.commander import Commander
from vehicles.mav.commands import (decode_position_target, decode_rover_position_target,
                                   decode_set_attitude_target)
from vehicles.mav.config import EndpointConfig
from vehicles.mav.control_mode import Setpoints
from vehicles.mav.geofence import points_from_items
from vehicles.mav.geofence_monitor import GeofenceMonitor
from vehicles.mav.handlers import CommandHandlers
from vehicles.mav.mission_protocol import FENCE, RALLY, MissionProtocol
from vehicles.mav.offboard import OffboardSetpoints
from vehicles.mav.params_protocol import ParamTable
from vehicles.mav.position_hold import rover_heading
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.signing import advance_timestamp, enable_outgoing, require_signatures
from vehicles.mav.streams import StreamScheduler
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

logger = logging.getLogger(__name__)
SOURCES = ("bus", "udp")
# offboard setpoint messages, and the short names their refusals use
_SETPOINT_NAMES = {"SET_ATTITUDE_TARGET": "SET_ATT_TARGET", "SET_POSITION_TARGET_LOCAL_NED": "SET_POS_TARGET",
                   "SET_POSITION_TARGET_GLOBAL_INT": "SET_POS_TARGET_GLOBAL"}
_MISSION_MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                     "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL",
                     "MISSION_SET_CURRENT")
STATUSTEXT_CHUNK = 50  # characters of one STATUSTEXT


@dataclasses.dataclass
class EndpointCounters:
    """Frame accounting for summary.json (all counts since construction)."""

    frames_received: int = 0
    frames_handled: int = 0
    bad_crc: int = 0
    bad_frames: int = 0
    truncated: int = 0
    unknown_messages: int = 0
    other_target: int = 0
    rejected_setpoints: int = 0
    rejected_commands: int = 0
    rejected_params: int = 0
    unsigned_refused: int = 0
    bad_signature_refused: int = 0
    failsafes: int = 0
    frames_sent: int = 0
    internal_errors: int = 0


class VehicleEndpoint:
    """MAVLink endpoint of vehicle ``config.system_id`` (see docs/mavlink.md).

    Parameters
    ----------
    config : EndpointConfig
        Ids, vehicle profile, home, stream rates, parameter table, signing.
    """

    def __init__(self, config: EndpointConfig) -> None:
        self.config = config
        self.counters = EndpointCounters()
        self.params = ParamTable(config.params)
        self.offboard = OffboardSetpoints()
        self.commander = Commander(config.profile, self.params, self.offboard, config.home)
        self.controller = config.profile.controller(self.params.value_or, config.gravity_mps2)
        self.geofence = GeofenceMonitor(self.commander, config.home)
        self.commander.arming_checks.append(self.geofence.arming_refusal)
        self.commander.mission_checks.append(self.geofence.mission_refusal)
        self.missions = MissionProtocol(self.send, self.statustext, self._mission_changed, self._plan_changed)
        self._statustext_id = 0
        self._mission_current_due_us = 0
        self.streams = StreamScheduler(config.stream_rates_hz)
        self._codec = MavCodec(config.system_id, config.component_id)
        if config.signing.sign_outgoing:
            enable_outgoing(self._codec.mav, config.signing)
        self._parsers = {source: new_parser() for source in SOURCES}
        self._setpoint_decoders = {"SET_ATTITUDE_TARGET": self._attitude_target,
                                   "SET_POSITION_TARGET_LOCAL_NED": self._position_target,
                                   "SET_POSITION_TARGET_GLOBAL_INT": self._position_target}
        if config.signing.required:
            require_signatures(self._parsers["udp"], config.signing)
        self._handlers = CommandHandlers(self)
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
        """Queue a STATUSTEXT; a text over 50 characters goes in MAVLink 2 chunks.

        A short text is one message with id 0; a long one is cut into 50-character chunks
        sharing a nonzero id, chunk_seq counting from 0, the last chunk shorter than 50
        (an empty one follows when the text fills its chunks exactly), as PX4 sends them.
        """
        logger.info("sys %d statustext %d: %s", self.system_id, severity, text)
        data = text.encode("ascii", "replace")
        if len(data) <= STATUSTEXT_CHUNK:
            self.send(mavlink.MAVLink_statustext_message(severity, data, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [data[i:i + STATUSTEXT_CHUNK] for i in range(0, len(data), STATUSTEXT_CHUNK)]
        if len(chunks[-1]) == STATUSTEXT_CHUNK:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self.send(mavlink.MAVLink_statustext_message(severity, chunk, self._statustext_id, seq))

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
        cmd = self.commander
        if cmd.failsafe and not self._failsafe_seen:
            self.counters.failsafes += 1
        self._failsafe_seen = cmd.failsafe
        for severity, text in cmd.events:
            self.statustext(severity, text)
        cmd.events.clear()
        nav = cmd.navigator
        for seq in nav.reached:
            self.send(mavlink.MAVLink_mission_item_reached_message(seq))
        nav.reached.clear()
        if nav.current_changed:
            nav.current_changed = False
            self.missions.current = min(nav.current, max(0, len(self.missions.mission) - 1))
            self.send(self._mission_current())

    def _mission_changed(self) -> None:
        cmd = self.commander
        cmd.mission = list(self.missions.mission)
        cmd.mission_current = self.missions.current
        if cmd.mode is FlightMode.AUTO_MISSION:
            cmd.set_mode(self._t_us, FlightMode.AUTO_LOITER)

    def _plan_changed(self, mission_type: int) -> None:
        plan = self.missions.plans[mission_type]
        if mission_type == FENCE:
            self.geofence.set_plan(plan)
        elif mission_type == RALLY:
            self.commander.navigator.rally_m = points_from_items(plan, self.config.home)

    def _mission_current(self) -> mavlink.MAVLink_message:
        cmd = self.commander
        state = None
        if self.missions.mission and cmd.mode is FlightMode.AUTO_MISSION and cmd.armed:
            state = (mavlink.MISSION_STATE_COMPLETE if cmd.navigator.finished
                     else mavlink.MISSION_STATE_ACTIVE)
        return self.missions.current_message(state)

    def update(self, t_us: int, snapshot: VehicleSnapshot) -> None:
        """Advance to ``t_us`` with the newest ground truth and queue the due telemetry."""
        t_us = self._advance(t_us)
        self.commander.observe(t_us, snapshot)
        self.geofence.update(t_us, snapshot)
        self.missions.tick(t_us)
        self._flush_events()
        for name in self.streams.due(t_us):
            self.send(self.stream_message(name, t_us))
        # PX4 streams MISSION_CURRENT at 1 Hz; here only while a mission is stored
        if self.missions.mission and t_us >= self._mission_current_due_us:
            self._mission_current_due_us = t_us + 1_000_000
            self.send(self._mission_current())

    def active_command(self, t_us: int) -> VehicleCommand:
        """Command for the physics at ``t_us`` (runs the failsafe timer first)."""
        t_us = self._advance(t_us)
        command = self._vehicle_command(t_us)
        self._flush_events()
        return command

    def _vehicle_command(self, t_us: int) -> VehicleCommand:
        """Commander decides, the profile's controller tracks what that decision selects."""
        cmd = self.commander
        control = cmd.control_mode(t_us)
        setpoints = Setpoints(self.offboard, cmd.hold_target(), cmd.nav_target)
        return self.controller.command(t_us, control, setpoints, cmd.snapshot)

    def stream_message(self, name: str, t_us: int) -> mavlink.MAVLink_message:
        """The telemetry message ``name`` (a STREAM_NAMES entry) at ``t_us``."""
        cmd = self.commander
        snap = cmd.snapshot or VehicleSnapshot.at_rest(gravity_mps2=self.config.gravity_mps2)
        home = self.config.home
        if name == "HEARTBEAT":
            return telemetry.heartbeat(self.config.profile.mav_type, cmd.mode, cmd.armed, cmd.failsafe)
        if name == "SYS_STATUS":
            return telemetry.sys_status(snap, not self.geofence.breached)
        if name == "EXTENDED_SYS_STATE":
            return telemetry.extended_sys_state(cmd.landed_state())
        if name == "ATTITUDE":
            return telemetry.attitude(snap, t_us)
        if name == "ATTITUDE_QUATERNION":
            return telemetry.attitude_quaternion(snap, t_us)
        if name == "LOCAL_POSITION_NED":
            return telemetry.local_position_ned(snap, t_us)
        if name == "GLOBAL_POSITION_INT":
            return telemetry.global_position_int(snap, home, t_us)
        if name == "HIGHRES_IMU":
            return telemetry.highres_imu(snap, home, self.config.magnetic_field_gauss, t_us)
        if name == "ATTITUDE_TARGET":
            return telemetry.attitude_target(self._vehicle_command(t_us), cmd.snapshot, t_us)
        if name == "GPS_RAW_INT":
            return telemetry.gps_raw_int(snap, home, t_us)
        if name == "VFR_HUD":
            return telemetry.vfr_hud(snap, self._vehicle_command(t_us), home)
        if name == "HOME_POSITION":
            return telemetry.home_position(home, t_us)
        raise KeyError(name)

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
        if source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, not {source!r}")
        t_us = self._advance(t_us)
        messages, truncated, failed = parse_datagram(self._parsers[source], data)
        self.counters.internal_errors += failed
        self.counters.truncated += truncated
        signed_only = source == "udp" and self.config.signing.required
        authentic = False
        for msg in messages:
            kind = msg.get_type()
            if kind != "BAD_DATA" and not kind.startswith("UNKNOWN"):
                authentic = authentic or msg.get_signed() or not signed_only
            self._dispatch(msg, t_us)
        self._flush_events()
        return authentic

    def _dispatch(self, msg: mavlink.MAVLink_message, t_us: int) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            reason = str(getattr(msg, "reason", ""))
            if "CRC" in reason:
                self.counters.bad_crc += 1
            elif "signature" in reason:
                data = bytes(msg.data)
                signed = len(data) > 2 and data[0] == 0xFD and data[2] & 0x01
                if signed:
                    self.counters.bad_signature_refused += 1
                else:
                    self.counters.unsigned_refused += 1
            else:
                self.counters.bad_frames += 1
            return
        self.counters.frames_received += 1
        if kind.startswith("UNKNOWN"):
            self.counters.unknown_messages += 1
            return
        try:
            handled = self._handle(msg, kind, t_us)
        except Exception:  # a handler bug must not take the vehicle down
            logger.exception("handler failure on %s", kind)
            self.counters.internal_errors += 1
            return
        if handled:
            self.counters.frames_handled += 1

    def _targets_me(self, target_system: int, target_component: int, broadcast_ok: bool) -> bool:
        system_ok = target_system == self.system_id or (broadcast_ok and target_system == 0)
        ok = system_ok and target_component in (0, self.config.component_id)
        if not ok:
            self.counters.other_target += 1
        return ok

    def _handle(self, msg: mavlink.MAVLink_message, kind: str, t_us: int) -> bool:
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            broadcast = msg.command in (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                                        mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION)
            if self._targets_me(msg.target_system, msg.target_component, broadcast):
                self._handlers.command(msg, t_us)
                return True
            return False
        if kind in _SETPOINT_NAMES:
            if not self._targets_me(msg.target_system, msg.target_component, True):
                return False
            taken = self.config.profile.setpoint_messages
            if kind not in taken:
                return self._refuse_setpoint(_SETPOINT_NAMES[kind], f"use {_SETPOINT_NAMES[taken[0]]}")
            return self._setpoint_decoders[kind](msg, t_us)
        if kind in _MISSION_MESSAGES:
            if not self._targets_me(msg.target_system, msg.target_component, False):
                return False
            self.missions.handle(msg, kind, t_us)
            if kind == "MISSION_SET_CURRENT":
                self.mission_set_current()
            return True
        if kind == "FILE_TRANSFER_PROTOCOL":
            if msg.target_system not in (0, self.system_id):
                self.counters.other_target += 1
                return False
            self._ftp_nak(msg)
            return True
        if kind == "SET_MODE":
            if msg.target_system != self.system_id:
                self.counters.other_target += 1
                return False
            self._handlers.set_mode(msg.base_mode, msg.custom_mode, t_us)
            return True
        if kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            if not self._targets_me(msg.target_system, msg.target_component, False):
                return False
            self._handlers.param_or_mission(msg, kind)
            return True
        if kind == "PING":
            if msg.target_system == 0:
                self.send(mavlink.MAVLink_ping_message(msg.time_usec, msg.seq,
                                                       msg.get_srcSystem(), msg.get_srcComponent()))
            return True
        if kind == "TIMESYNC":
            if msg.tc1 == 0:
                self.send(mavlink.MAVLink_timesync_message(int(t_us) * 1000, msg.ts1))
            return True
        return kind == "HEARTBEAT"

    def _refuse_setpoint(self, name: str, reason: str) -> bool:
        self.counters.rejected_setpoints += 1
        self.statustext(mavlink.MAV_SEVERITY_WARNING, f"{name} refused: {reason}")
        return False

    def _attitude_target(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        p = self.params.get
        rp_max = min(p("MC_ROLLRATE_MAX"), p("MC_PITCHRATE_MAX"))
        result = decode_set_attitude_target(msg, math.radians(p("MPC_TILTMAX_AIR")),
                                            math.radians(p("MC_YAWRATE_MAX")), math.radians(rp_max))
        if isinstance(result, str):
            return self._refuse_setpoint("SET_ATT_TARGET", result)
        self.offboard.accept_attitude(t_us, result)
        return True

    def mission_set_current(self) -> None:
        """After the current mission item changed: tell the commander; in flight, go there."""
        cmd = self.commander
        cmd.mission_current = self.missions.current
        if cmd.mode is FlightMode.AUTO_MISSION and cmd.armed and cmd.snapshot is not None:
            cmd.navigator.start_mission(cmd.mission, cmd.mission_current, cmd.snapshot)

    def _ftp_nak(self, msg: mavlink.MAVLink_message) -> None:
        """MAVLink FTP is not offered: every request gets a NAK (so a GCS falls back at once).

        The reply mirrors the request header (seq + 1, session, req_opcode) with opcode
        NAK (129), size 1 and error code 1 (Fail), as PX4's MavlinkFTP answers a request
        it cannot serve.
        """
        request = bytes(msg.payload)
        seq = int.from_bytes(request[0:2], "little") if len(request) >= 2 else 0
        session = request[2] if len(request) > 2 else 0
        opcode = request[3] if len(request) > 3 else 0
        payload = bytearray(251)
        payload[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        payload[2], payload[3], payload[4], payload[5] = session, 129, 1, opcode
        payload[12] = 1  # ERR_FAIL
        self.send(mavlink.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)))

    def _position_target(self, msg: mavlink.MAVLink_message, t_us: int) -> bool:
        snap = self.commander.snapshot
        heading = 0.0 if snap is None else rover_heading(snap)
        p = self.params.get
        if self.config.profile.multicopter:
            home = self.config.home

            def position_of(lat: float, lon: float, alt: float, relative: bool):
                return telemetry.enu_from_geodetic(lat, lon, alt + home.alt_m if relative else alt, home)

            result = decode_position_target(msg, heading, position_of)
            if isinstance(result, str):
                return self._refuse_setpoint(_SETPOINT_NAMES[msg.get_type()], result)
            self.offboard.accept_position(t_us, result)
            return True
        result = decode_rover_position_target(msg, heading, p("GND_MAX_ACC"),
                                              math.radians(p("GND_MAX_YAWRATE")))
        if isinstance(result, str):
            return self._refuse_setpoint("SET_POS_TARGET", result)
        self.offboard.accept_rover(t_us, result)
        return True

    def counters_dict(self) -> dict[str, int]:
        """Counters as a plain dict (summary.json)."""
        return dataclasses.asdict(self.counters)
