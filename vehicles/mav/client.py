"""VehicleClient: one mission's or tool's MAVLink link to one vehicle, transport-free.

What a MAVSDK user gets, for the lockstep bus: commands tracked until their COMMAND_ACK
(resent every ``retry_s`` of *simulated* time, a bounded number of tries, with a visible
result), PX4 modes by :class:`~vehicles.mav.px4_modes.FlightMode`, attitude, body-rate and rover
setpoints from ENU/FLU values, telemetry decoded into the typed values of
:mod:`vehicles.mav.client_telemetry`. No zenoh and no clock: each step the caller hands
:meth:`VehicleClient.receive` the frames of ``out_key`` with the step's sim time and
publishes :meth:`VehicleClient.take_frames` on ``in_key``::

    mav = VehicleClient(1)
    mav.receive(inbox.payload(mav.out_key), info.t_us)   # first, every step
    mav.attitude_setpoint(info.t_us, 0.0, 0.0, yaw_rate=0.0, thrust=0.4)
    if mav.last(MAV_CMD_COMPONENT_ARM_DISARM) is None:
        mav.arm()
    context.publish(mav.in_key, mav.take_frames())
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection

from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import flu_to_frd, quaternion_enu_flu_to_ned_frd, quaternion_from_euler_zxy
from bridge.schemas.keys import mav_in, mav_out
from vehicles.mav.client_telemetry import (
    DECODERS, Attitude, Battery, CommandAck, CommandResult, CommandStatus, Heartbeat, Imu, LocalPosition,
    StatusText, Telemetry,
)
from vehicles.mav.codec import MavCodec, command_long, new_parser, parse_datagram, select_frames
from vehicles.mav.px4_modes import FlightMode

log = logging.getLogger(__name__)
FORCE_ARM = 21196  # param2 of ARM_DISARM that forces it (PX4)
_RATES_IGNORED = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                  | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE)
_ROVER_MASK = (0b111111 | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE  # position, velocity, afy
               | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE)
# what the client itself acts on (state, command tracking, the log), decoded whatever the user reads
_ALWAYS_DECODED = ("HEARTBEAT", "COMMAND_ACK", "STATUSTEXT")
_TELEMETRY_MESSAGES = {Imu: "HIGHRES_IMU", LocalPosition: "LOCAL_POSITION_NED", Attitude: "ATTITUDE",
                       Battery: "SYS_STATUS"}

__all__ = ["Attitude", "Battery", "CommandAck", "CommandResult", "CommandStatus", "Heartbeat", "Imu",
           "LocalPosition", "StatusText", "Telemetry", "VehicleClient"]


class _Command:
    """A command and its tracking state (the client's own; users see CommandResult)."""

    def __init__(self, ticket: int, command: int, params: tuple[float, ...], frame: int | None,
                 t_us: int) -> None:
        self.ticket, self.command, self.params, self.frame = ticket, command, params, frame
        self.status, self.result, self.tries = CommandStatus.PENDING, None, 0
        self.issued_us = self.sent_us = self.updated_us = t_us

    def snapshot(self) -> CommandResult:
        return CommandResult(self.command, self.status, self.result, self.tries, self.issued_us,
                             self.updated_us)


class VehicleClient:
    """MAVLink client of vehicle ``target_system`` (see the module docstring).

    Commands with the same MAV_CMD go one at a time, in the order issued; a command is
    sent at once (or when the one before it with its id is done), resent every
    ``retry_s`` of sim time without an ACK or after MAV_RESULT_TEMPORARILY_REJECTED, and
    after ``max_tries`` sends ends ``TIMED_OUT`` (no ACK) or ``REFUSED``. Any other
    result than ACCEPTED or IN_PROGRESS refuses it at once.

    Parameters
    ----------
    target_system, target_component : int
        MAVLink ids of the vehicle (component 1: its autopilot).
    system_id, component_id : int
        The client's own ids (default: an onboard computer, as a companion would be).
    retry_s : float
        Sim time between sends of an unanswered command, s.
    max_tries : int
        Sends of one command before it is given up.
    telemetry : collection of type, optional
        The telemetry values the user reads, of :class:`Imu`, :class:`LocalPosition`,
        :class:`Attitude` and :class:`Battery` (default: all four). HEARTBEAT, COMMAND_ACK
        and STATUSTEXT are always decoded (mode, armed, command tracking, the log). Frames
        of any other message type are skipped by their header, never decoded.
    """

    def __init__(self, target_system: int, *, system_id: int = 245,
                 component_id: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER, target_component: int = 1,
                 retry_s: float = 0.5, max_tries: int = 5,
                 telemetry: Collection[type] = tuple(_TELEMETRY_MESSAGES)) -> None:
        if max_tries < 1 or not retry_s > 0.0:
            raise ValueError("max_tries must be >= 1 and retry_s > 0")
        unknown = set(telemetry) - set(_TELEMETRY_MESSAGES)
        if unknown:
            raise ValueError(f"telemetry takes {sorted(t.__name__ for t in _TELEMETRY_MESSAGES)}, "
                             f"not {sorted(getattr(t, '__name__', repr(t)) for t in unknown)}")
        names = _ALWAYS_DECODED + tuple(_TELEMETRY_MESSAGES[kind] for kind in telemetry)
        self._decoded_ids = frozenset(getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in names)
        self.target_system, self.target_component = target_system, target_component
        self.system_id, self.component_id = system_id, component_id
        self.in_key, self.out_key = mav_in(target_system), mav_out(target_system)
        self.retry_us, self.max_tries = round(retry_s * 1e6), max_tries
        self._codec = MavCodec(system_id, component_id)
        self._parser = new_parser()
        self.t_us = 0
        self._commands: list[_Command] = []
        self._last_attitude: tuple = (None, None, None)
        self._pending: list[_Command] = []
        self.heartbeat: Heartbeat | None = None
        self.imu: Imu | None = None
        self.local_position: LocalPosition | None = None
        self.attitude: Attitude | None = None
        self.battery: Battery | None = None  # SYS_STATUS
        self.acks: list[CommandAck] = []
        self.statustexts: list[StatusText] = []

    # --- frames in and out ----------------------------------------------------------------
    def receive(self, frames: bytes, t_us: int) -> list[Telemetry]:
        """Take the vehicle's frames of one step at sim time ``t_us``; call it every step.

        Updates the latest telemetry, resolves commands by their COMMAND_ACK and resends or
        gives up the unanswered ones: ``t_us`` is the client's clock. Returns the values
        decoded from ``frames``, in order (frames from other systems, and of types the
        client does not read, are skipped).
        """
        self.t_us = int(t_us)
        decoded = []
        frames = select_frames(frames, self._decoded_ids) if frames else frames
        messages = parse_datagram(self._parser, frames).messages if frames else []
        for msg in messages:
            decode = DECODERS.get(msg.get_type())
            if decode is None or msg.get_srcSystem() != self.target_system:
                continue
            heartbeat = isinstance(msg, mavlink.MAVLink_heartbeat_message)
            if heartbeat and msg.get_srcComponent() != self.target_component:
                continue  # a camera or gimbal of the vehicle
            if isinstance(msg, mavlink.MAVLink_command_ack_message) and not self._for_me(msg):
                continue
            value = decode(msg, self.t_us)
            decoded.append(value)
            self._keep(value)
        self._service()
        return decoded

    def take_frames(self) -> bytes:
        """What to publish on ``in_key`` now: the frames packed since the last call."""
        return b"".join(self._codec.take())

    def _for_me(self, ack: mavlink.MAVLink_command_ack_message) -> bool:
        return ack.target_system in (0, self.system_id) and ack.target_component in (0, self.component_id)

    def _keep(self, value: Telemetry) -> None:
        if isinstance(value, Heartbeat):
            self.heartbeat = value
        elif isinstance(value, Imu):
            self.imu = value
        elif isinstance(value, LocalPosition):
            self.local_position = value
        elif isinstance(value, Attitude):
            self.attitude = value
        elif isinstance(value, Battery):
            self.battery = value
        elif isinstance(value, CommandAck):
            self.acks.append(value)
            self._on_ack(value)
        elif isinstance(value, StatusText):
            self.statustexts.append(value)
            log.info("vehicle %d says (severity %d): %s", self.target_system, value.severity, value.text)

    # --- vehicle state ----------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        """Whether the last HEARTBEAT said armed (False before one came)."""
        return self.heartbeat is not None and self.heartbeat.armed

    @property
    def mode(self) -> FlightMode | None:
        """PX4 flight mode of the last HEARTBEAT (None before one came or if unknown)."""
        return None if self.heartbeat is None else self.heartbeat.mode

    # --- commands ---------------------------------------------------------------------------
    def command_long(self, command: int, *params: float) -> int:
        """Send COMMAND_LONG ``command`` (up to seven params) tracked to its ACK; its ticket."""
        return self._issue(command, tuple(float(p) for p in params), None)

    def command_int(self, command: int, frame: int, *params: float) -> int:
        """Send COMMAND_INT (param1-4, x, y, z; x and y in degE7 for global frames); its ticket."""
        return self._issue(command, tuple(float(p) for p in params), frame)

    def arm(self, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM arm (``force``: PX4's 21196 override)."""
        return self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, FORCE_ARM if force else 0.0)

    def disarm(self, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM disarm (``force``: even in the air)."""
        return self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE_ARM if force else 0.0)

    def set_mode(self, mode: FlightMode) -> int:
        """MAV_CMD_DO_SET_MODE to the PX4 custom mode of ``mode``."""
        return self.command_long(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                 mode.main_mode, mode.sub_mode)

    def takeoff(self, altitude_m: float) -> int:
        """MAV_CMD_NAV_TAKEOFF to ``altitude_m`` above home (COMMAND_INT, relative altitude)."""
        return self.command_int(mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                0.0, 0.0, 0.0, math.nan, 0.0, 0.0, altitude_m)

    def land(self) -> int:
        """MAV_CMD_NAV_LAND where the vehicle is."""
        return self.command_long(mavlink.MAV_CMD_NAV_LAND)

    def release_gripper(self, instance: int = 1) -> int:
        """MAV_CMD_DO_GRIPPER GRIPPER_ACTION_RELEASE: open the cargo hook, let the load go
        (MAVSDK's ``gripper.release``); the vehicle says "Gripper released"."""
        return self.command_long(mavlink.MAV_CMD_DO_GRIPPER, instance, mavlink.GRIPPER_ACTION_RELEASE)

    def grab_gripper(self, instance: int = 1) -> int:
        """MAV_CMD_DO_GRIPPER GRIPPER_ACTION_GRAB: close the cargo hook on what hangs within
        its reach (MAVSDK's ``gripper.grab``); the vehicle says "Gripper grabbed <body>" or
        why nothing was caught (vehicles.mav.gripper)."""
        return self.command_long(mavlink.MAV_CMD_DO_GRIPPER, instance, mavlink.GRIPPER_ACTION_GRAB)

    def request_interval(self, message_id: int, rate_hz: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: stream ``message_id`` at ``rate_hz`` (0 stops it)."""
        interval_us = 1e6 / rate_hz if rate_hz > 0.0 else -1.0
        return self.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, interval_us)

    def result(self, ticket: int) -> CommandResult:
        """Where the command with ``ticket`` stands."""
        return self._commands[ticket].snapshot()

    def last(self, command: int) -> CommandResult | None:
        """The latest command issued with MAV_CMD ``command``, or None if none was."""
        for tracked in reversed(self._commands):
            if tracked.command == command:
                return tracked.snapshot()
        return None

    def results(self) -> list[CommandResult]:
        """Every command issued, in order."""
        return [tracked.snapshot() for tracked in self._commands]

    def _issue(self, command: int, params: tuple[float, ...], frame: int | None) -> int:
        tracked = _Command(len(self._commands), command, params, frame, self.t_us)
        self._commands.append(tracked)
        self._pending.append(tracked)
        self._service()
        return tracked.ticket

    def _send(self, tracked: _Command) -> None:
        target, component = self.target_system, self.target_component
        if tracked.frame is None:
            msg = command_long(target, component, tracked.command, tracked.params,
                               confirmation=min(tracked.tries, 255))
        else:
            p1, p2, p3, p4, x, y, z = tracked.params + (0.0,) * (7 - len(tracked.params))
            msg = mavlink.MAVLink_command_int_message(target, component, tracked.frame, tracked.command,
                                                      0, 0, p1, p2, p3, p4, int(x), int(y), z)
        self._codec.send(msg)
        tracked.tries += 1
        tracked.sent_us = tracked.updated_us = self.t_us

    def _finish(self, tracked: _Command, status: CommandStatus) -> None:
        tracked.status, tracked.updated_us = status, self.t_us
        if status is not CommandStatus.ACCEPTED:
            log.warning("vehicle %d: command %d %s (result %s, %d tries)", self.target_system,
                        tracked.command, status.value, tracked.result, tracked.tries)

    def _on_ack(self, ack: CommandAck) -> None:
        tracked = next((c for c in self._pending if c.command == ack.command and c.tries), None)
        if tracked is None:
            return
        tracked.result, tracked.updated_us = ack.result, self.t_us
        if ack.result == mavlink.MAV_RESULT_ACCEPTED:
            self._finish(tracked, CommandStatus.ACCEPTED)
        elif ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
            tracked.sent_us = self.t_us  # the final ACK follows: wait, do not resend yet
        elif ack.result != mavlink.MAV_RESULT_TEMPORARILY_REJECTED or tracked.tries >= self.max_tries:
            self._finish(tracked, CommandStatus.REFUSED)

    def _service(self) -> None:
        """Send, resend or give up pending commands (the first of each MAV_CMD only)."""
        busy = set()
        for tracked in self._pending:
            if tracked.status is not CommandStatus.PENDING or tracked.command in busy:
                continue
            if tracked.tries and self.t_us - tracked.sent_us < self.retry_us:
                busy.add(tracked.command)
                continue
            if tracked.tries >= self.max_tries:
                answered = tracked.result is not None
                self._finish(tracked, CommandStatus.REFUSED if answered else CommandStatus.TIMED_OUT)
                continue  # the next one with this id may go now
            self._send(tracked)
            busy.add(tracked.command)
        self._pending = [c for c in self._pending if c.status is CommandStatus.PENDING]

    # --- setpoints --------------------------------------------------------------------------
    def attitude_setpoint(self, t_us: int, roll: float, pitch: float, yaw: float | None = None,
                          yaw_rate: float | None = 0.0, thrust: float = 0.0) -> None:
        """SET_ATTITUDE_TARGET of a multicopter, from ENU/FLU values (docs/mavlink.md).

        Parameters
        ----------
        t_us : int
            Sim time, us (time_boot_ms).
        roll, pitch, yaw : float
            z-x-y angles (2.48) of the body FLU in world ENU, rad; ``yaw`` None sends
            heading 0, which the vehicle ignores unless ``yaw_rate`` is None.
        yaw_rate : float or None
            Body yaw rate about z up, rad/s; None: track the heading ``yaw`` instead.
        thrust : float
            Normalized collective thrust in [0, 1] (the vehicle refuses anything else).
        """
        mask = _RATES_IGNORED
        if yaw_rate is None:
            if yaw is None:
                raise ValueError("an attitude setpoint needs a yaw or a yaw rate")
            mask |= mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
        angles = (roll, pitch, 0.0 if yaw is None else yaw, 0.0 if yaw_rate is None else yaw_rate)
        if angles != self._last_attitude[0]:  # a held setpoint is converted once
            q = quaternion_enu_flu_to_ned_frd(quaternion_from_euler_zxy(*angles[:3]))
            self._last_attitude = angles, [float(v) for v in q], float(flu_to_frd((0.0, 0.0, angles[3]))[2])
        _, q_ned_frd, rate_frd = self._last_attitude
        self._codec.send(mavlink.MAVLink_set_attitude_target_message(
            _time_boot_ms(t_us), self.target_system, self.target_component, mask, q_ned_frd,
            0.0, 0.0, rate_frd, float(thrust)))

    def rate_setpoint(self, t_us: int, roll_rate: float, pitch_rate: float, yaw_rate: float,
                      thrust: float) -> None:
        """SET_ATTITUDE_TARGET body-rate setpoint (PX4 offboard rate mode), from FLU values.

        The attitude is ignored (ATTITUDE_IGNORE set) and the three body rates are sent in
        FRD, as MAVSDK's ``set_attitude_rate`` does.

        Parameters
        ----------
        t_us : int
            Sim time, us (time_boot_ms).
        roll_rate, pitch_rate, yaw_rate : float
            Body rates about FLU x (forward), y (left), z (up), rad/s.
        thrust : float
            Normalized collective thrust in [0, 1].
        """
        p, q, r = (float(v) for v in flu_to_frd((roll_rate, pitch_rate, yaw_rate)))
        self._codec.send(mavlink.MAVLink_set_attitude_target_message(
            _time_boot_ms(t_us), self.target_system, self.target_component,
            mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE, [1.0, 0.0, 0.0, 0.0], p, q, r, float(thrust)))

    def rover_setpoint(self, t_us: int, forward_accel: float, turn_rate: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED of a rover: ``a_i`` (m/s^2) and ``omega_i`` (rad/s, ENU) of (3.3)."""
        rate_frd = float(flu_to_frd((0.0, 0.0, turn_rate))[2])
        self._codec.send(mavlink.MAVLink_set_position_target_local_ned_message(
            _time_boot_ms(t_us), self.target_system, self.target_component, mavlink.MAV_FRAME_BODY_FRD,
            _ROVER_MASK, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(forward_accel), 0.0, 0.0, 0.0, rate_frd))


class OffboardHandshake:
    """Arm, then OFFBOARD, each tracked to its ACK by ``client`` (resent in sim time).

    Call :meth:`advance` once per step, before sending the step's setpoint (PX4 needs a
    setpoint stream before it accepts OFFBOARD); it is True from the step the OFFBOARD
    mode was accepted.
    """

    def __init__(self, client: VehicleClient) -> None:
        self.client = client
        self._arm: int | None = None
        self._offboard: int | None = None

    def advance(self) -> bool:
        """Issue what is due; True once OFFBOARD was accepted."""
        client = self.client
        if self._arm is None:
            self._arm = client.arm()
        elif self._offboard is None and client.result(self._arm).accepted:
            self._offboard = client.set_mode(FlightMode.OFFBOARD)
        return self._offboard is not None and client.result(self._offboard).accepted

    @property
    def refused(self) -> list[str]:
        """Every command the vehicle refused, as ``"command C result R"``."""
        return [f"command {a.command} result {a.result}" for a in self.client.acks if not a.accepted]


def _time_boot_ms(t_us: int) -> int:
    return (int(t_us) // 1000) & 0xFFFFFFFF
