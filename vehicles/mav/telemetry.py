"""Telemetry messages of a vehicle snapshot, as PX4 SITL sends them (pure functions).

Every function returns a pymavlink message object; the endpoint packs it. Time fields
come from the simulated time ``t_us`` (time since boot = sim time). World quantities are
converted ENU -> NED and body quantities FLU -> FRD in :mod:`bridge.geometry` only (the
snapshot carries its fields in NED/FRD, :class:`~vehicles.mav.types.VehicleSnapshot`).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import (euler_zxy_from_quaternion, euler_zyx_from_quaternion, flu_to_frd,
                             quaternion_enu_flu_to_ned_frd, quaternion_from_euler_zxy, rotation_from_quaternion)
from vehicles.mav.config import HomeConfig
from vehicles.mav.px4_modes import FlightMode, base_mode_flags
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

_WGS84_A = 6378137.0
_WGS84_E2 = 6.69437999014e-3
_SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
            | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mavlink.MAV_SYS_STATUS_AHRS
            | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY | mavlink.MAV_SYS_STATUS_PREARM_CHECK
            | mavlink.MAV_SYS_STATUS_GEOFENCE)  # healthy unless breached (vehicles.mav.geofence_monitor)
# what every vehicle answers: parameters, COMMAND_INT, the mission protocol with fence and
# rally plans (vehicles.mav.mission_protocol); no MAVLink FTP (answered with a NAK)
_CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                 | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                 | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                 | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
_SETPOINT_CAPABILITIES = {
    "SET_ATTITUDE_TARGET": mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET,
    "SET_POSITION_TARGET_LOCAL_NED": mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
    "SET_POSITION_TARGET_GLOBAL_INT": mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT,
}
PX4_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255  # v1.14.0, FIRMWARE_VERSION_TYPE_OFFICIAL


def geodetic_from_enu(position_m: np.ndarray, home: HomeConfig) -> tuple[float, float, float]:
    """Latitude, longitude (deg) and altitude AMSL (m) of an ENU point (flat earth).

    Local tangent plane at home with the WGS-84 meridian (M) and prime-vertical (N) radii
    of curvature: lat = lat0 + north/M, lon = lon0 + east/(N cos lat0). Error < 1 mm for a
    few hundred metres around home, far below any GPS.
    """
    lat0 = math.radians(home.lat_deg)
    w = math.sqrt(1.0 - _WGS84_E2 * math.sin(lat0) ** 2)
    meridian = _WGS84_A * (1.0 - _WGS84_E2) / w**3
    prime_vertical = _WGS84_A / w
    east, north, up = (float(x) for x in position_m)
    lat = home.lat_deg + math.degrees(north / meridian)
    lon = home.lon_deg + math.degrees(east / (prime_vertical * math.cos(lat0)))
    return lat, lon, home.alt_m + up


def enu_from_geodetic(lat_deg: float, lon_deg: float, alt_m: float, home: HomeConfig) -> np.ndarray:
    """ENU point (m, shape (3,)) of a latitude, longitude (deg) and altitude AMSL (m).

    The inverse of :func:`geodetic_from_enu` (same flat-earth radii).
    """
    lat0 = math.radians(home.lat_deg)
    w = math.sqrt(1.0 - _WGS84_E2 * math.sin(lat0) ** 2)
    meridian = _WGS84_A * (1.0 - _WGS84_E2) / w**3
    prime_vertical = _WGS84_A / w
    north = math.radians(lat_deg - home.lat_deg) * meridian
    east = math.radians(lon_deg - home.lon_deg) * prime_vertical * math.cos(lat0)
    return np.array([east, north, alt_m - home.alt_m])


def _ms(t_us: int) -> int:
    return (int(t_us) // 1000) & 0xFFFFFFFF


def _i16(x: float) -> int:
    return min(max(round(x), -32768), 32767)


def _cdeg_heading(yaw_ned: float) -> int:
    return int(round(math.degrees(yaw_ned) * 100.0)) % 36000


def heartbeat(mav_type: int, mode: FlightMode, armed: bool, failsafe: bool,
              ) -> mavlink.MAVLink_heartbeat_message:
    """HEARTBEAT as PX4 sends it (MAV_AUTOPILOT_PX4, PX4 custom mode) for a ``mav_type`` vehicle."""
    state = mavlink.MAV_STATE_CRITICAL if failsafe else (
        mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY)
    return mavlink.MAVLink_heartbeat_message(
        mav_type, mavlink.MAV_AUTOPILOT_PX4, base_mode_flags(mode, armed),
        mode.custom_mode, state, 3)


def sys_status(snapshot: VehicleSnapshot, geofence_ok: bool = True, battery_ok: bool = True,
               ) -> mavlink.MAVLink_sys_status_message:
    """SYS_STATUS: all simulated sensors present, enabled and healthy (GEOFENCE unhealthy
    while ``geofence_ok`` is False, a breach; BATTERY while ``battery_ok`` is False, a
    critical or emergency level); voltage, current and remaining if modeled."""
    volt = 0xFFFF if math.isnan(snapshot.battery_voltage_v) else int(
        np.clip(snapshot.battery_voltage_v * 1000.0, 0, 0xFFFE))
    amp = -1 if math.isnan(snapshot.battery_current_a) else int(
        np.clip(snapshot.battery_current_a * 100.0, -32768, 32767))
    rem = -1 if math.isnan(snapshot.battery_remaining) else int(
        np.clip(round(snapshot.battery_remaining * 100.0), 0, 100))
    health = _SENSORS if geofence_ok else _SENSORS & ~mavlink.MAV_SYS_STATUS_GEOFENCE
    if not battery_ok:
        health &= ~mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    return mavlink.MAVLink_sys_status_message(
        _SENSORS, _SENSORS, health, 0, volt, amp, rem, 0, 0, 0, 0, 0, 0)


def attitude(snapshot: VehicleSnapshot, t_us: int) -> mavlink.MAVLink_attitude_message:
    """ATTITUDE: z-y-x Euler angles of body FRD in NED and FRD body rates."""
    roll, pitch, yaw = euler_zyx_from_quaternion(snapshot.attitude_q_ned_frd)
    p, q, r = snapshot.angular_rate_frd_radps
    return mavlink.MAVLink_attitude_message(_ms(t_us), roll, pitch, yaw, p, q, r)


def attitude_quaternion(snapshot: VehicleSnapshot, t_us: int,
                        ) -> mavlink.MAVLink_attitude_quaternion_message:
    """ATTITUDE_QUATERNION: q (w, x, y, z) of body FRD -> NED and FRD body rates."""
    w, x, y, z = snapshot.attitude_q_ned_frd
    p, q, r = snapshot.angular_rate_frd_radps
    return mavlink.MAVLink_attitude_quaternion_message(_ms(t_us), w, x, y, z, p, q, r,
                                                        [0.0, 0.0, 0.0, 0.0])


def local_position_ned(snapshot: VehicleSnapshot, t_us: int,
                       ) -> mavlink.MAVLink_local_position_ned_message:
    """LOCAL_POSITION_NED: position and velocity in NED about the ENU origin."""
    x, y, z = snapshot.position_ned_m
    vx, vy, vz = snapshot.velocity_ned_mps
    return mavlink.MAVLink_local_position_ned_message(_ms(t_us), x, y, z, vx, vy, vz)


def global_position_int(snapshot: VehicleSnapshot, home: HomeConfig, t_us: int,
                        ) -> mavlink.MAVLink_global_position_int_message:
    """GLOBAL_POSITION_INT from :func:`geodetic_from_enu`; velocities cm/s NED."""
    lat, lon, alt = geodetic_from_enu(snapshot.position_m, home)
    vn, ve, vd = snapshot.velocity_ned_mps
    _, _, yaw = euler_zyx_from_quaternion(snapshot.attitude_q_ned_frd)
    return mavlink.MAVLink_global_position_int_message(
        _ms(t_us), int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000.0)),
        int(round(float(snapshot.position_m[2]) * 1000.0)), _i16(vn * 100.0),
        _i16(ve * 100.0), _i16(vd * 100.0), _cdeg_heading(yaw))


def gps_raw_int(snapshot: VehicleSnapshot, home: HomeConfig, t_us: int,
                ) -> mavlink.MAVLink_gps_raw_int_message:
    """GPS_RAW_INT: a perfect 3D fix (12 satellites, HDOP 1.0) at the true position."""
    lat, lon, alt = geodetic_from_enu(snapshot.position_m, home)
    vn, ve, _ = snapshot.velocity_ned_mps
    speed = math.hypot(vn, ve)
    cog = _cdeg_heading(math.atan2(ve, vn)) if speed > 0.01 else 0xFFFF
    return mavlink.MAVLink_gps_raw_int_message(
        int(t_us), mavlink.GPS_FIX_TYPE_3D_FIX, int(round(lat * 1e7)), int(round(lon * 1e7)),
        int(round(alt * 1000.0)), 100, 100, min(int(round(speed * 100.0)), 0xFFFE), cog, 12)


def highres_imu(snapshot: VehicleSnapshot, home: HomeConfig, field_gauss: np.ndarray,
                t_us: int) -> mavlink.MAVLink_highres_imu_message:
    """HIGHRES_IMU: FRD specific force, rates, magnetometer; ISA barometer at altitude."""
    ax, ay, az = snapshot.specific_force_frd_mps2.tolist()
    gx, gy, gz = snapshot.angular_rate_frd_radps.tolist()
    # the earth field in the body frame: R^T b
    body_field = rotation_from_quaternion(snapshot.attitude_q).T @ np.asarray(field_gauss, dtype=float)
    mx, my, mz = flu_to_frd(body_field).tolist()
    alt = home.alt_m + float(snapshot.position_m[2])
    pressure_hpa = 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588
    temperature = 15.0 - 6.5e-3 * alt
    return mavlink.MAVLink_highres_imu_message(
        int(t_us), ax, ay, az, gx, gy, gz, mx, my, mz, pressure_hpa, 0.0, alt, temperature,
        0x1BFF, 0)


def vfr_hud(snapshot: VehicleSnapshot, command: VehicleCommand, home: HomeConfig,
            ) -> mavlink.MAVLink_vfr_hud_message:
    """VFR_HUD: ground speed as airspeed (no wind), heading deg, throttle %."""
    vn, ve, vd = snapshot.velocity_ned_mps
    _, _, yaw = euler_zyx_from_quaternion(snapshot.attitude_q_ned_frd)
    speed = math.hypot(vn, ve)
    throttle = int(round(100.0 * command.thrust_normalized)) if command.armed else 0
    return mavlink.MAVLink_vfr_hud_message(speed, speed, _cdeg_heading(yaw) // 100, throttle,
                                           home.alt_m + float(snapshot.position_m[2]), -vd)


def extended_sys_state(landed_state: int) -> mavlink.MAVLink_extended_sys_state_message:
    """EXTENDED_SYS_STATE (no VTOL)."""
    return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED,
                                                      landed_state)


def attitude_target(command: VehicleCommand, snapshot: VehicleSnapshot | None, t_us: int,
                    ) -> mavlink.MAVLink_attitude_target_message:
    """ATTITUDE_TARGET echoing the active command, back in NED/FRD.

    Roll and pitch are the command's; yaw is its tracked heading, or the current heading
    when only a yaw rate is commanded.
    """
    yaw = command.yaw_rad
    if math.isnan(yaw):
        yaw = 0.0 if snapshot is None else euler_zxy_from_quaternion(snapshot.attitude_q)[2]
    q_enu = quaternion_from_euler_zxy(command.roll_rad, command.pitch_rad, yaw)
    mask = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
            | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE)
    return mavlink.MAVLink_attitude_target_message(
        _ms(t_us), mask, list(quaternion_enu_flu_to_ned_frd(q_enu)), 0.0, 0.0,
        -command.yaw_rate_radps, command.thrust_normalized)


def home_position(home: HomeConfig, t_us: int) -> mavlink.MAVLink_home_position_message:
    """HOME_POSITION: the ENU origin."""
    return mavlink.MAVLink_home_position_message(
        int(round(home.lat_deg * 1e7)), int(round(home.lon_deg * 1e7)),
        int(round(home.alt_m * 1000.0)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
        int(t_us))


def capabilities(setpoint_messages: tuple[str, ...]) -> int:
    """MAV_PROTOCOL_CAPABILITY bits of a vehicle taking ``setpoint_messages`` offboard."""
    bits = _CAPABILITIES
    for name in setpoint_messages:
        bits |= _SETPOINT_CAPABILITIES[name]
    return bits


def autopilot_version(system_id: int, setpoint_messages: tuple[str, ...] = ()) -> mavlink.MAVLink_autopilot_version_message:
    """AUTOPILOT_VERSION of a PX4 v1.14 SITL build (uid from the system id)."""
    return mavlink.MAVLink_autopilot_version_message(
        capabilities(setpoint_messages), PX4_VERSION, PX4_VERSION, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
        int(system_id))

