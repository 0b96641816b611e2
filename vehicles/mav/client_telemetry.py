"""Typed values a :class:`vehicles.mav.client.VehicleClient` decodes (ENU/FLU, SI units).

Each value carries ``t_us``, the sim time the client received it; vehicle-side stamps
(``time_usec``, ``time_boot_ms``) are kept as the vehicle sent them. NED/FRD become
ENU/FLU in :mod:`bridge.geometry` only.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import frd_to_flu, ned_to_enu, quaternion_from_euler_zyx, quaternion_ned_frd_to_enu_flu
from vehicles.mav.px4_modes import FlightMode, decode_custom_mode, mode_from_px4


class CommandStatus(enum.Enum):
    """Where a tracked command stands."""

    PENDING = "pending"
    ACCEPTED = "accepted"
    REFUSED = "refused"
    TIMED_OUT = "timed out"


@dataclass(frozen=True)
class CommandResult:
    """One command as the client tracked it.

    Attributes
    ----------
    command : int
        MAV_CMD.
    status : CommandStatus
    result : int or None
        MAV_RESULT of its last COMMAND_ACK (None: none came).
    tries : int
        Times it was sent.
    issued_us, updated_us : int
        Sim time it was issued and of its last change (ACK, resend, give-up), us.
    """

    command: int
    status: CommandStatus
    result: int | None
    tries: int
    issued_us: int
    updated_us: int

    @property
    def accepted(self) -> bool:
        return self.status is CommandStatus.ACCEPTED

    @property
    def done(self) -> bool:
        """Accepted, refused or timed out: nothing more will be sent for it."""
        return self.status is not CommandStatus.PENDING


@dataclass(frozen=True)
class CommandAck:
    """COMMAND_ACK addressed to the client: MAV_CMD ``command`` got MAV_RESULT ``result``."""

    t_us: int
    command: int
    result: int

    @property
    def accepted(self) -> bool:
        return self.result == mavlink.MAV_RESULT_ACCEPTED


@dataclass(frozen=True)
class Heartbeat:
    """HEARTBEAT of the vehicle's autopilot.

    ``mode`` is its PX4 flight mode (None if the custom mode is not one skyground knows);
    ``system_status`` is MAV_STATE (CRITICAL after a failsafe).
    """

    t_us: int
    mav_type: int
    armed: bool
    mode: FlightMode | None
    system_status: int


@dataclass(frozen=True)
class Imu:
    """HIGHRES_IMU.

    Attributes
    ----------
    time_usec : int
        The vehicle's stamp: sim time of the sample, us.
    specific_force_mps2 : ndarray
        Accelerometer, m/s^2, body FLU, shape (3,) ((0, 0, +g) at rest).
    angular_rate_radps : ndarray
        Gyroscope, rad/s, body FLU, shape (3,).
    """

    t_us: int
    time_usec: int
    specific_force_mps2: np.ndarray
    angular_rate_radps: np.ndarray


@dataclass(frozen=True)
class LocalPosition:
    """LOCAL_POSITION_NED as ENU: position, m, and velocity, m/s, world ENU, shape (3,)."""

    t_us: int
    time_boot_ms: int
    position_m: np.ndarray
    velocity_mps: np.ndarray


@dataclass(frozen=True)
class Attitude:
    """ATTITUDE as ENU/FLU: unit quaternion (w, x, y, z) body FLU -> world ENU, shape (4,),
    and body rate, rad/s, FLU, shape (3,)."""

    t_us: int
    time_boot_ms: int
    attitude_q: np.ndarray
    angular_rate_radps: np.ndarray


@dataclass(frozen=True)
class StatusText:
    """STATUSTEXT: MAV_SEVERITY and text."""

    t_us: int
    severity: int
    text: str


@dataclass(frozen=True)
class SysStatus:
    """SYS_STATUS: the battery as the vehicle reports it (what a ground station shows).

    ``battery_remaining`` is the fraction 0..1 (None: the vehicle does not model it, -1 on
    the wire), ``voltage_v`` in volts (None: UINT16_MAX, not sent).
    """

    t_us: int
    battery_remaining: float | None
    voltage_v: float | None


Telemetry = CommandAck | Heartbeat | Imu | LocalPosition | Attitude | StatusText | SysStatus


def _heartbeat(msg: mavlink.MAVLink_heartbeat_message, t_us: int) -> Heartbeat:
    mode = None
    if msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        mode = mode_from_px4(*decode_custom_mode(msg.custom_mode))
    return Heartbeat(t_us, int(msg.type), bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
                     mode, int(msg.system_status))


def _imu(msg: mavlink.MAVLink_highres_imu_message, t_us: int) -> Imu:
    return Imu(t_us, int(msg.time_usec), frd_to_flu(np.array([msg.xacc, msg.yacc, msg.zacc], dtype=float)),
               frd_to_flu(np.array([msg.xgyro, msg.ygyro, msg.zgyro], dtype=float)))


def _local_position(msg: mavlink.MAVLink_local_position_ned_message, t_us: int) -> LocalPosition:
    return LocalPosition(t_us, int(msg.time_boot_ms), ned_to_enu(np.array([msg.x, msg.y, msg.z])),
                         ned_to_enu(np.array([msg.vx, msg.vy, msg.vz])))


def _attitude(msg: mavlink.MAVLink_attitude_message, t_us: int) -> Attitude:
    q_ned_frd = quaternion_from_euler_zyx(msg.roll, msg.pitch, msg.yaw)
    return Attitude(t_us, int(msg.time_boot_ms), quaternion_ned_frd_to_enu_flu(q_ned_frd),
                    frd_to_flu(np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed])))


DECODERS: dict[str, Callable[[mavlink.MAVLink_message, int], Telemetry]] = {
    "HEARTBEAT": _heartbeat,
    "COMMAND_ACK": lambda msg, t_us: CommandAck(t_us, int(msg.command), int(msg.result)),
    "HIGHRES_IMU": _imu,
    "LOCAL_POSITION_NED": _local_position,
    "ATTITUDE": _attitude,
    "STATUSTEXT": lambda msg, t_us: StatusText(t_us, int(msg.severity), str(msg.text)),
    "SYS_STATUS": lambda msg, t_us: SysStatus(
        t_us, None if msg.battery_remaining < 0 else msg.battery_remaining / 100.0,
        None if msg.voltage_battery == 0xFFFF else msg.voltage_battery / 1000.0),
}
