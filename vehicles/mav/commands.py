"""Decoding and validation of offboard setpoints (pure; NED/FRD in, ENU/FLU out).

Each decoder returns a partial setpoint (None where the type_mask says "ignore") or a
string naming why the message is refused; the endpoint merges partial setpoints into the
active one, so an ignored field keeps its previous value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import euler_zxy_from_quaternion, quaternion_ned_frd_to_enu_flu
from vehicles.mav.types import ARRAY_ROWS

_ATT_ROLL_RATE = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
_ATT_PITCH_RATE = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
_ATT_YAW_RATE = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
_ATT_THRUST = mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
_ATT_ATTITUDE = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_POS_VEL_IGNORE = 0b111111  # x, y, z, vx, vy, vz
_POS_AX = mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
_POS_AY = mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
_POS_FORCE = mavlink.POSITION_TARGET_TYPEMASK_FORCE_SET
_POS_YAW = mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
_POS_YAW_RATE = mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
_LOCAL_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_OFFSET_NED)
_BODY_FRAMES = (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED,
                mavlink.MAV_FRAME_BODY_FRD)


@dataclasses.dataclass(frozen=True)
class AttitudeSetpoint:
    """Partial quadrotor setpoint from SET_ATTITUDE_TARGET (ENU/FLU; None = ignored).

    roll_rad, pitch_rad, yaw_rad are the z-x-y angles (2.48) of the commanded attitude;
    yaw_rate_radps is about body z up; thrust_normalized in [0, 1]. roll_rate_radps and
    pitch_rate_radps (body FLU x and y, rad/s) are set only by a body-rate setpoint
    (attitude ignored, PX4's offboard rate mode), which always carries all three rates.
    """

    roll_rad: float | None = None
    pitch_rad: float | None = None
    yaw_rad: float | None = None
    yaw_rate_radps: float | None = None
    thrust_normalized: float | None = None
    roll_rate_radps: float | None = None
    pitch_rate_radps: float | None = None

    @property
    def body_rates(self) -> bool:
        """Whether this is a body-rate setpoint (roll, pitch and yaw rate, no attitude)."""
        return self.roll_rate_radps is not None


@dataclasses.dataclass(frozen=True)
class RoverSetpoint:
    """Partial rover setpoint from SET_POSITION_TARGET_LOCAL_NED (None = ignored).

    forward_accel_mps2 is ``a_i`` and turn_rate_radps is ``omega_i`` of (3.3), ENU.
    velocity_mps is a ground-velocity setpoint (east, north), m/s, ENU: the rover steers
    its heading along it and holds its speed (PX4 rover offboard velocity).
    """

    forward_accel_mps2: float | None = None
    turn_rate_radps: float | None = None
    velocity_mps: tuple[float, float] | None = None


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class TargetAttitude(NamedTuple):
    """A SET_ATTITUDE_TARGET quaternion's norm and, normalised, its ENU/FLU attitude as the
    z-x-y angles of (2.48), rad (NaN where the quaternion is not finite or zero)."""

    norm: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float


def target_attitudes(msgs: Sequence[mavlink.MAVLink_set_attitude_target_message]) -> list[TargetAttitude]:
    """The :class:`TargetAttitude` of each message, computed for the whole batch at once.

    A vehicle participant receives one SET_ATTITUDE_TARGET per vehicle and step: from
    ``ARRAY_ROWS`` messages on (vehicles.mav.types) the frame conversion (bridge.geometry) and
    the angles run as arrays over all of them, below one message at a time on floats (the
    same formulas, so the same bits). Whether the quaternion is acceptable is
    :func:`decode_set_attitude_target`'s.
    """
    if len(msgs) < ARRAY_ROWS:
        return [_target_attitude(msg) for msg in msgs]
    w, x, y, z = np.array([msg.q for msg in msgs], dtype=float).T
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        norm = np.sqrt(w * w + x * x + y * y + z * z)
        unit = np.stack((w / norm, x / norm, y / norm, z / norm), axis=-1)
        roll, pitch, yaw = euler_zxy_from_quaternion(quaternion_ned_frd_to_enu_flu(unit))
    return [TargetAttitude(*row) for row in zip(norm.tolist(), roll.tolist(), pitch.tolist(), yaw.tolist(),
                                                strict=True)]


def _target_attitude(msg: mavlink.MAVLink_set_attitude_target_message) -> TargetAttitude:
    """:func:`target_attitudes` of one message, on floats."""
    w, x, y, z = (float(v) for v in msg.q)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(norm) and norm > 0.0):
        return TargetAttitude(norm, math.nan, math.nan, math.nan)
    q_enu_flu = quaternion_ned_frd_to_enu_flu((w / norm, x / norm, y / norm, z / norm))
    return TargetAttitude(norm, *euler_zxy_from_quaternion(q_enu_flu))


def attitudes_by_message(msgs: Sequence[mavlink.MAVLink_message]) -> dict[int, TargetAttitude]:
    """:func:`target_attitudes` of the SET_ATTITUDE_TARGET messages among ``msgs``, by ``id``
    of the message (valid while the messages live)."""
    targets = [msg for msg in msgs if msg.get_type() == "SET_ATTITUDE_TARGET"]
    return {id(msg): attitude for msg, attitude in zip(targets, target_attitudes(targets), strict=True)}


def decode_set_attitude_target(msg: mavlink.MAVLink_set_attitude_target_message,
                               tilt_max_rad: float, yaw_rate_max_radps: float,
                               roll_pitch_rate_max_radps: float = math.radians(220.0),
                               attitude: TargetAttitude | None = None,
                               ) -> AttitudeSetpoint | str:
    """SET_ATTITUDE_TARGET -> AttitudeSetpoint, or the reason it is refused.

    ``attitude`` is the message's :func:`target_attitudes` entry, when a batch computed it
    (None: computed here, a batch of one).

    Two setpoints are accepted, as PX4's offboard attitude and rate modes (MAVSDK
    ``set_attitude`` and ``set_attitude_rate``):

    * attitude: the NED/FRD quaternion becomes an ENU/FLU one (bridge.geometry) and is
      split into the z-x-y angles of (2.48); body_yaw_rate (FRD, z down) becomes an ENU yaw
      rate by a sign flip; body roll/pitch rates are ignored (the FCU's attitude law makes
      its own);
    * body rates: ATTITUDE_IGNORE set and all three body rates given (FRD, converted to
      FLU: p kept, q and r negated); the FCU's rate loop tracks them. A rate setpoint
      that leaves out some of the three rates is refused (PX4 needs all three too).
    """
    mask = int(msg.type_mask)
    use_att = not mask & _ATT_ATTITUDE
    use_rate = not mask & _ATT_YAW_RATE
    use_thrust = not mask & _ATT_THRUST
    use_rp = not mask & _ATT_ROLL_RATE, not mask & _ATT_PITCH_RATE
    if not (use_att or use_rate or use_thrust):
        return "SET_ATTITUDE_TARGET ignores every field"
    fields: dict[str, float] = {}
    if not use_att and any(use_rp):
        if not (all(use_rp) and use_rate):
            return "body-rate setpoint needs roll, pitch and yaw rates"
        p, q = float(msg.body_roll_rate), float(msg.body_pitch_rate)
        if not _finite(p, q):
            return "body roll/pitch rate not finite"
        if max(abs(p), abs(q)) > roll_pitch_rate_max_radps:
            return f"body roll/pitch rate {max(abs(p), abs(q)):.3g} rad/s out of range"
        fields.update(roll_rate_radps=p, pitch_rate_radps=-q)
    if use_att:
        if not _finite(*msg.q):
            return "attitude quaternion not finite"
        norm, roll, pitch, yaw = attitude or target_attitudes([msg])[0]
        if abs(norm - 1.0) > 0.1:
            return f"attitude quaternion norm {norm:.3g} not 1"
        tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
        if tilt > tilt_max_rad:
            return f"tilt {math.degrees(tilt):.0f} deg above {math.degrees(tilt_max_rad):.0f}"
        fields.update(roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw)
    if use_rate:
        rate = float(msg.body_yaw_rate)
        if not _finite(rate):
            return "body_yaw_rate not finite"
        if abs(rate) > yaw_rate_max_radps:
            return f"body_yaw_rate {rate:.3g} rad/s out of range"
        fields["yaw_rate_radps"] = -rate
    if use_thrust:
        thrust = float(msg.thrust)
        if not _finite(thrust):
            return "thrust not finite"
        if not 0.0 <= thrust <= 1.0:
            return f"thrust {thrust:.3g} outside [0, 1]"
        fields["thrust_normalized"] = thrust
    return AttitudeSetpoint(**fields)


def decode_rover_position_target(msg: mavlink.MAVLink_set_position_target_local_ned_message,
                                 heading_rad: float, accel_max: float, turn_rate_max: float,
                                 ) -> RoverSetpoint | str:
    """SET_POSITION_TARGET_LOCAL_NED -> RoverSetpoint, or the reason it is refused.

    Acceleration (+ yaw rate) setpoints, or horizontal velocity setpoints (position and
    acceleration ignored; vx, vy NED, or forward vx in body frames), are accepted. In MAV_FRAME_LOCAL_NED / LOCAL_OFFSET_NED the horizontal NED
    acceleration is projected on the rover heading ``heading_rad`` (ENU); in BODY_NED,
    BODY_OFFSET_NED and BODY_FRD ``afx`` is the forward acceleration. The lateral part is
    dropped (a unicycle (3.3) cannot accelerate sideways). yaw_rate (NED, z down) becomes
    the ENU turn rate by a sign flip.
    """
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    if frame not in _LOCAL_FRAMES + _BODY_FRAMES:
        return f"coordinate frame {frame} unsupported"
    if mask & _POS_FORCE:
        return "force setpoints unsupported"
    velocity_only = (mask & _POS_IGNORE == _POS_IGNORE and mask & 0b11000 == 0
                     and mask & _ACC_IGNORE == _ACC_IGNORE)
    if mask & _POS_VEL_IGNORE != _POS_VEL_IGNORE and not velocity_only:
        return "rover accepts acceleration or velocity setpoints"
    if not mask & _POS_YAW and mask & _POS_YAW_RATE:
        return "yaw setpoints unsupported, send yaw_rate"
    fields: dict[str, float] = {}
    if velocity_only:
        v_north, v_east = float(msg.vx), float(msg.vy)
        if not _finite(v_north, v_east):
            return "velocity not finite"
        if frame in _BODY_FRAMES:  # forward, right about the heading
            forward, right = v_north, v_east
            v_east = forward * math.cos(heading_rad) + right * math.sin(heading_rad)
            v_north = forward * math.sin(heading_rad) - right * math.cos(heading_rad)
        if math.hypot(v_north, v_east) > 10.0:
            return "velocity above 10 m/s"
        return RoverSetpoint(velocity_mps=(v_east, v_north))
    if not mask & _POS_AX:
        if frame in _LOCAL_FRAMES:
            if mask & _POS_AY:
                return "local-frame acceleration needs afx and afy"
            a_north, a_east = float(msg.afx), float(msg.afy)
            if not _finite(a_north, a_east):
                return "acceleration not finite"
            accel = a_east * math.cos(heading_rad) + a_north * math.sin(heading_rad)
        else:
            accel = float(msg.afx)
            if not _finite(accel):
                return "acceleration not finite"
        if abs(accel) > accel_max:
            return f"forward acceleration {accel:.3g} m/s^2 out of range"
        fields["forward_accel_mps2"] = accel
    if not mask & _POS_YAW_RATE:
        rate = float(msg.yaw_rate)
        if not _finite(rate):
            return "yaw_rate not finite"
        if abs(rate) > turn_rate_max:
            return f"yaw_rate {rate:.3g} rad/s out of range"
        fields["turn_rate_radps"] = -rate
    if not fields:
        return "setpoint ignores every field"
    return RoverSetpoint(**fields)


_POS_IGNORE = 0b111  # x, y, z
_VEL_IGNORE = 0b111000  # vx, vy, vz
_ACC_IGNORE = 0b111000000  # afx, afy, afz
_GLOBAL_FRAMES = (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                  mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT)


@dataclasses.dataclass(frozen=True)
class PositionTarget:
    """Quadrotor offboard setpoint from SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT (ENU).

    position_m, velocity_mps, acceleration_mps2 : ndarray, world ENU, shape (3,), NaN where
    the type_mask ignores the axis. yaw_rad (ENU heading) or yaw_rate_radps (about z up),
    None when ignored (both None: hold the current heading).
    """

    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    yaw_rad: float | None = None
    yaw_rate_radps: float | None = None

    @property
    def acceleration_only(self) -> bool:
        """Neither position nor velocity given: PX4's acceleration setpoint."""
        return bool(np.isnan(self.position_m).all() and np.isnan(self.velocity_mps).all())


def _axes(mask: int, shift: int, values) -> list[float]:
    return [math.nan if mask & (1 << (shift + i)) else float(v) for i, v in enumerate(values)]


def decode_position_target(msg, heading_rad: float, position_of=None,
                           velocity_max: float = 12.0, accel_max: float = 20.0,
                           ) -> PositionTarget | str:
    """SET_POSITION_TARGET_LOCAL_NED or _GLOBAL_INT -> PositionTarget, or why it is refused.

    PX4's offboard semantics (docs/mavlink.md "Offboard"): each of position, velocity and
    acceleration is used where its bits are clear; velocity and acceleration given with a
    position are feed-forward; an axis with velocity but no position is velocity-controlled;
    acceleration alone is an acceleration setpoint. yaw wins over yaw_rate; with both
    ignored the heading is held. Frames: LOCAL_NED (about the ENU origin), BODY_NED /
    BODY_FRD (velocity and acceleration rotated by the current heading, no position),
    GLOBAL_INT / GLOBAL_RELATIVE_ALT_INT (``position_of(lat_deg, lon_deg, alt_m,
    relative)`` gives the ENU point).

    Parameters
    ----------
    heading_rad : float
        Current heading, rad, ENU (body frames).
    velocity_max, accel_max : float
        Largest accepted |v|, m/s, and |a|, m/s^2.
    """
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    global_msg = msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"
    if global_msg and frame not in _GLOBAL_FRAMES:
        return f"coordinate frame {frame} unsupported"
    if not global_msg and frame not in _LOCAL_FRAMES + _BODY_FRAMES:
        return f"coordinate frame {frame} unsupported"
    if mask & _POS_FORCE:
        return "force setpoints unsupported"
    if global_msg:
        raw = _axes(mask, 0, (msg.lat_int, msg.lon_int, msg.alt))
        if not all(math.isnan(v) for v in raw):
            if any(math.isnan(v) for v in raw):
                return "global setpoint needs lat, lon and alt together"
            if not (_finite(*raw) and abs(raw[0]) <= 9e8 and abs(raw[1]) <= 1.8e9):
                return "lat/lon/alt out of range"
            relative = frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT)
            position = np.asarray(position_of(raw[0] * 1e-7, raw[1] * 1e-7, raw[2], relative), dtype=float)
        else:
            position = np.full(3, math.nan)
    else:
        north, east, down = _axes(mask, 0, (msg.x, msg.y, msg.z))
        position = np.array([east, north, -down])
        if frame in _BODY_FRAMES and not np.isnan(position).all():
            return "body-frame position setpoints unsupported"
    vn, ve, vd = _axes(mask, 3, (msg.vx, msg.vy, msg.vz))
    an, ae, ad = _axes(mask, 6, (msg.afx, msg.afy, msg.afz))
    velocity, accel = np.array([ve, vn, -vd]), np.array([ae, an, -ad])
    for name, values in (("position", position), ("velocity", velocity), ("acceleration", accel)):
        if np.isinf(values).any():
            return f"{name} not finite"
    if frame in _BODY_FRAMES:  # forward/right/down about the heading -> ENU
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        rot = np.array([[s, c, 0.0], [-c, s, 0.0], [0.0, 0.0, 1.0]])  # (right, fwd, up) -> ENU
        # an ignored (NaN) forward or right component leaves both horizontal axes ignored
        velocity, accel = rot @ velocity, rot @ accel
    if np.isnan(position).all() and np.isnan(velocity).all() and np.isnan(accel).all():
        return "setpoint ignores position, velocity and acceleration"
    if np.nan_to_num(np.abs(velocity)).max() > velocity_max:
        return f"velocity above {velocity_max:.3g} m/s"
    if np.nan_to_num(np.abs(accel)).max() > accel_max:
        return f"acceleration above {accel_max:.3g} m/s^2"
    if np.isnan(position).all() and np.isnan(velocity).all() and np.isnan(accel).any():
        return "acceleration setpoint needs afx, afy and afz"
    yaw = yaw_rate = None
    if not mask & _POS_YAW:
        if not _finite(float(msg.yaw)):
            return "yaw not finite"
        yaw = math.pi / 2 - float(msg.yaw)  # NED heading (cw from north) -> ENU (ccw from east)
    elif not mask & _POS_YAW_RATE:
        if not _finite(float(msg.yaw_rate)):
            return "yaw_rate not finite"
        yaw_rate = -float(msg.yaw_rate)
    return PositionTarget(position, velocity, accel, yaw, yaw_rate)
