"""PX4 offboard semantics: entry refusal, setpoint decoding, loss failsafe, hold, rover."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import quaternion_enu_flu_to_ned_frd, quaternion_from_euler_zxy, rotation_from_quaternion
from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.gcs import GroundStation
from vehicles.mav.position_hold import HoldGains, quadrotor_track

SYSID = 3
OFFBOARD = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
IGNORE_RATES = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE)


def make(kind="quadrotor", **params):
    return VehicleEndpoint(load_endpoint_config(SYSID, kind, {"params": params}))


def attitude_sp(gcs, roll=0.0, pitch=0.0, yaw=0.0, yaw_rate_ned=0.0, thrust=0.5,
                mask=IGNORE_RATES, q=None):
    if q is None:
        q = quaternion_enu_flu_to_ned_frd(quaternion_from_euler_zxy(roll, pitch, yaw))
    return gcs.frame(mavlink.MAVLink_set_attitude_target_message(
        0, SYSID, 1, mask, list(q), 0.0, 0.0, yaw_rate_ned, thrust))


def results(ep, gcs, command):
    return [(m.result) for m in gcs.parse(ep.drain())
            if m.get_type() == "COMMAND_ACK" and m.command == command]


def set_offboard(ep, gcs, t_us):
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, *OFFBOARD), t_us, "bus")
    return results(ep, gcs, mavlink.MAV_CMD_DO_SET_MODE)


def test_offboard_refused_without_setpoint_stream_then_accepted():
    ep, gcs = make(), GroundStation()
    assert set_offboard(ep, gcs, 0) == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]
    assert ep.active_command(0).mode is FlightMode.AUTO_LOITER
    ep.receive(attitude_sp(gcs), 100_000, "bus")
    assert set_offboard(ep, gcs, 200_000) == [mavlink.MAV_RESULT_ACCEPTED]
    assert ep.active_command(200_000).mode is FlightMode.OFFBOARD


def test_stale_setpoints_do_not_allow_offboard():
    ep, gcs = make(), GroundStation()
    ep.receive(attitude_sp(gcs), 0, "bus")
    assert set_offboard(ep, gcs, 1_010_000) == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]


def test_setpoint_maps_ned_quaternion_to_enu_roll_pitch_and_yaw_rate():
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(attitude_sp(gcs, roll=0.1, pitch=-0.2, yaw=1.0, yaw_rate_ned=0.3, thrust=0.6),
               0, "bus")
    set_offboard(ep, gcs, 0)
    cmd = ep.active_command(0)
    assert cmd.armed and cmd.mode is FlightMode.OFFBOARD
    assert (cmd.roll_rad, cmd.pitch_rad) == pytest.approx((0.1, -0.2))
    assert cmd.yaw_rate_radps == pytest.approx(-0.3)  # NED yaw rate z-down -> ENU z-up
    assert cmd.thrust_normalized == pytest.approx(0.6)
    # ATTITUDE_TARGET echoes the setpoint back in NED
    ep.update(0, VehicleSnapshot.at_rest())
    echo = [m for m in gcs.parse(ep.drain()) if m.get_type() == "ATTITUDE_TARGET"][0]
    assert echo.thrust == pytest.approx(0.6) and echo.body_yaw_rate == pytest.approx(0.3)
    expected = quaternion_enu_flu_to_ned_frd(quaternion_from_euler_zxy(0.1, -0.2, 1.0))
    assert abs(np.dot(echo.q, expected)) == pytest.approx(1.0, abs=1e-6)


def test_positive_ned_pitch_nose_up_becomes_negative_flu_pitch():
    # FRD pitch up 0.2 rad about y-right, heading north (NED yaw 0)
    q_ned = np.array([math.cos(0.1), 0.0, math.sin(0.1), 0.0])
    ep, gcs = make(), GroundStation()
    ep.receive(attitude_sp(gcs, q=q_ned), 0, "bus")
    set_offboard(ep, gcs, 0)
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    cmd = ep.active_command(0)
    assert cmd.pitch_rad == pytest.approx(-0.2) and cmd.roll_rad == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("field, value, words", [
    ("thrust", math.nan, "thrust"), ("thrust", 1.5, "thrust"), ("thrust", -0.1, "thrust"),
    ("yaw_rate_ned", math.inf, "yaw_rate"), ("yaw_rate_ned", 10.0, "yaw_rate"),
    ("roll", math.radians(60.0), "tilt"),
    ("q", [math.nan, 0.0, 0.0, 0.0], "quaternion"), ("q", [0.2, 0.0, 0.0, 0.0], "norm"),
])
def test_bad_setpoints_refused_with_statustext_and_command_unchanged(field, value, words):
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(attitude_sp(gcs, roll=0.05, thrust=0.55), 0, "bus")
    set_offboard(ep, gcs, 0)
    before = ep.active_command(10_000)
    ep.receive(attitude_sp(gcs, **{field: value}), 10_000, "bus")
    texts = [m for m in gcs.parse(ep.drain()) if m.get_type() == "STATUSTEXT"]
    # one logical text: one message, or chunks of one id (MAVLink 2 id/chunk_seq) if long
    assert len({m.id for m in texts}) == 1 and [m.chunk_seq for m in texts] == list(range(len(texts)))
    assert texts[0].severity == mavlink.MAV_SEVERITY_WARNING
    assert words in "".join(m.text for m in texts)
    assert ep.active_command(10_000) == before
    assert ep.counters.rejected_setpoints == 1


def test_type_mask_ignored_fields_keep_previous_values():
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(attitude_sp(gcs, roll=0.1, thrust=0.7, yaw_rate_ned=0.2), 0, "bus")
    set_offboard(ep, gcs, 0)
    mask = IGNORE_RATES | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
    ep.receive(attitude_sp(gcs, roll=-0.1, thrust=0.0, mask=mask
                           | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE), 0, "bus")
    cmd = ep.active_command(0)
    assert cmd.roll_rad == pytest.approx(-0.1) and cmd.thrust_normalized == pytest.approx(0.7)
    ep.receive(attitude_sp(gcs, mask=0xFF), 0, "bus")  # ignores everything: refused
    assert ep.counters.rejected_setpoints == 1


def test_yaw_rate_ignored_tracks_quaternion_heading():
    ep, gcs = make(), GroundStation()
    ep.update(0, VehicleSnapshot.at_rest(yaw_rad=0.0))
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    mask = IGNORE_RATES | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    ep.receive(attitude_sp(gcs, yaw=0.5, mask=mask), 0, "bus")
    set_offboard(ep, gcs, 0)
    assert ep.active_command(0).yaw_rate_radps == pytest.approx(2.8 * 0.5)  # MC_YAW_P * error


def test_failsafe_after_com_of_loss_t_sim_seconds_only():
    ep, gcs = make(), GroundStation()
    snap = VehicleSnapshot(np.array([1.0, 2.0, 3.0]), np.zeros(3), np.array([1.0, 0, 0, 0]),
                           np.zeros(3), np.array([0.0, 0.0, 9.81]), landed=False)
    ep.update(0, snap)
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(attitude_sp(gcs), 0, "bus")
    set_offboard(ep, gcs, 0)
    ep.drain()
    # Sim time, not wall time: nothing happens however long we wait at t = 1.0 s
    assert ep.active_command(1_000_000).mode is FlightMode.OFFBOARD
    assert not ep.active_command(1_000_000).failsafe
    cmd = ep.active_command(1_000_001)
    assert cmd.failsafe and cmd.mode is FlightMode.AUTO_LOITER and cmd.armed
    texts = [m.text for m in gcs.parse(ep.drain()) if m.get_type() == "STATUSTEXT"]
    assert any("offboard" in t.lower() for t in texts)
    assert ep.counters.failsafes == 1
    # Hold: at the hold point, level, hover thrust
    assert (cmd.roll_rad, cmd.pitch_rad) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert cmd.thrust_normalized == pytest.approx(0.5)
    ep.update(1_010_000, snap)
    hb = [m for m in gcs.parse(ep.drain()) if m.get_type() == "HEARTBEAT"]
    assert [m.system_status for m in hb] == [mavlink.MAV_STATE_CRITICAL]  # the 1 Hz one due at 1 s


def test_failsafe_timeout_follows_param_and_land_action():
    ep, gcs = make(COM_OF_LOSS_T=0.5, COM_OBL_RC_ACT=4), GroundStation()
    ep.receive(attitude_sp(gcs), 0, "bus")
    set_offboard(ep, gcs, 0)
    assert not ep.active_command(500_000).failsafe
    cmd = ep.active_command(510_000)
    assert cmd.failsafe and cmd.mode is FlightMode.AUTO_LAND


def test_streaming_setpoints_keep_offboard():
    ep, gcs = make(), GroundStation()
    for t in range(0, 5_000_000, 100_000):
        ep.receive(attitude_sp(gcs), t, "bus")
        if t == 0:
            set_offboard(ep, gcs, 0)
        assert ep.active_command(t + 90_000).mode is FlightMode.OFFBOARD


def test_hold_controller_tilts_toward_target_per_2_50():
    gains = HoldGains()
    snap = VehicleSnapshot.at_rest(np.array([0.0, 0.0, 1.0]), yaw_rad=math.pi / 2)  # facing north
    roll, pitch, rate, thrust = quadrotor_track(snap, np.array([0.0, 0.1, 1.0]), np.zeros(3),
                                                math.pi / 2, gains)
    a_north = gains.xy_vel_p * gains.xy_p * 0.1  # K_v K_p e, (2.51)
    assert pitch == pytest.approx(math.asin(a_north / math.hypot(a_north, 9.81)))
    assert roll == pytest.approx(0.0, abs=1e-12) and rate == pytest.approx(0.0, abs=1e-12)
    assert thrust == pytest.approx(0.5 * math.hypot(a_north, 9.81) / 9.81)
    # target to the east while facing north = to the right: negative FLU... positive roll
    roll, pitch, _, _ = quadrotor_track(snap, np.array([0.1, 0.0, 1.0]), np.zeros(3),
                                        math.pi / 2, gains)
    assert roll > 0.0 and pitch == pytest.approx(0.0, abs=1e-12)


def test_arm_disarm_rules():
    ep, gcs = make(), GroundStation()
    flying = VehicleSnapshot(np.array([0, 0, 2.0]), np.zeros(3), np.array([1.0, 0, 0, 0]),
                             np.zeros(3), np.array([0, 0, 9.81]), landed=False)
    ep.update(0, flying)
    arm = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    ep.receive(gcs.command_long(SYSID, arm, 1), 0, "bus")
    ep.receive(gcs.command_long(SYSID, arm, 0), 0, "bus")
    ep.receive(gcs.command_long(SYSID, arm, math.nan), 0, "bus")
    assert results(ep, gcs, arm) == [mavlink.MAV_RESULT_ACCEPTED,
                                     mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
                                     mavlink.MAV_RESULT_DENIED]
    assert ep.active_command(0).armed
    ep.receive(gcs.command_long(SYSID, arm, 0, 21196), 0, "bus")
    assert results(ep, gcs, arm) == [mavlink.MAV_RESULT_ACCEPTED]
    assert not ep.active_command(0).armed


def test_takeoff_then_hold_and_land_disarms():
    ep, gcs = make(), GroundStation()
    ground = VehicleSnapshot.at_rest()
    ep.update(0, ground)
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7), 0, "bus")
    assert results(ep, gcs, mavlink.MAV_CMD_NAV_TAKEOFF) == [mavlink.MAV_RESULT_ACCEPTED]
    cmd = ep.active_command(0)
    assert cmd.mode is FlightMode.AUTO_TAKEOFF and cmd.thrust_normalized > 0.5
    up = VehicleSnapshot(np.array([0, 0, 2.45]), np.zeros(3), np.array([1.0, 0, 0, 0]),
                         np.zeros(3), np.array([0, 0, 9.81]), landed=False)
    ep.update(100_000, up)
    assert ep.active_command(100_000).mode is FlightMode.AUTO_LOITER
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_LAND), 200_000, "bus")
    cmd = ep.active_command(200_000)
    assert cmd.mode is FlightMode.AUTO_LAND and cmd.thrust_normalized < 0.5  # descending
    ep.update(300_000, ground)
    assert ep.active_command(2_200_000).armed  # COM_DISARM_LAND = 2 s not yet elapsed
    ep.update(2_300_000, ground)
    assert not ep.active_command(2_300_000).armed


def rover_sp(gcs, frame, mask, afx=0.0, afy=0.0, yaw_rate=0.0):
    return gcs.frame(mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, frame, mask, 0, 0, 0, 0, 0, 0, afx, afy, 0, 0, yaw_rate))


ROVER_MASK = 0b111111 | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE \
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE


def test_rover_acceleration_and_turn_rate_mapping():
    ep, gcs = make("rover"), GroundStation()
    ep.update(0, VehicleSnapshot.at_rest(yaw_rad=math.pi / 2))  # facing north
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(rover_sp(gcs, mavlink.MAV_FRAME_LOCAL_NED, ROVER_MASK, afx=0.5, afy=0.3, yaw_rate=0.2), 0, "bus")
    set_offboard(ep, gcs, 0)
    cmd = ep.active_command(0)
    assert cmd.mode is FlightMode.OFFBOARD
    assert cmd.forward_accel_mps2 == pytest.approx(0.5)  # north component = forward
    assert cmd.turn_rate_radps == pytest.approx(-0.2)
    ep.receive(rover_sp(gcs, mavlink.MAV_FRAME_BODY_FRD,
                        ROVER_MASK | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE, afx=-0.4, yaw_rate=-0.1), 0, "bus")
    cmd = ep.active_command(0)
    assert (cmd.forward_accel_mps2, cmd.turn_rate_radps) == pytest.approx((-0.4, 0.1))
    ep.receive(rover_sp(gcs, mavlink.MAV_FRAME_BODY_FRD, ROVER_MASK, afx=math.nan), 0, "bus")
    ep.receive(rover_sp(gcs, mavlink.MAV_FRAME_LOCAL_NED, 0), 0, "bus")  # position target
    assert ep.counters.rejected_setpoints == 2
    assert ep.active_command(0).forward_accel_mps2 == pytest.approx(-0.4)
    # loss failsafe: Hold brakes the rover
    moving = VehicleSnapshot(np.zeros(3), np.array([0.0, 0.3, 0.0]),
                             VehicleSnapshot.at_rest(yaw_rad=math.pi / 2).attitude_q,
                             np.zeros(3), np.array([0, 0, 9.81]))
    ep.update(1_500_000, moving)
    cmd = ep.active_command(1_500_000)
    assert cmd.failsafe and cmd.mode is FlightMode.AUTO_LOITER
    assert cmd.forward_accel_mps2 == pytest.approx(-2.0 * 0.3) and cmd.turn_rate_radps == 0.0


def test_rover_refuses_takeoff_and_attitude_setpoints():
    ep, gcs = make("rover"), GroundStation()
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7), 0, "bus")
    assert results(ep, gcs, mavlink.MAV_CMD_NAV_TAKEOFF) == [mavlink.MAV_RESULT_UNSUPPORTED]
    ep.receive(attitude_sp(gcs), 0, "bus")
    assert ep.counters.rejected_setpoints == 1


def test_hold_closed_loop_on_ideal_point_mass_converges():
    # ideal FCU: attitude follows the command instantly, thrust linear (hover at 0.5)
    ep, gcs = make(), GroundStation()
    p, v, yaw = np.array([1.0, -0.5, 1.5]), np.zeros(3), 0.3
    dt_us, g = 10_000, 9.81

    def snap():
        return VehicleSnapshot(p.copy(), v.copy(), quaternion_from_euler_zxy(0.0, 0.0, yaw),
                               np.zeros(3), np.array([0.0, 0.0, g]), landed=False)

    ep.update(0, VehicleSnapshot(np.array([0.0, 0.0, 2.0]), np.zeros(3),
                                 quaternion_from_euler_zxy(0.0, 0.0, 0.0), np.zeros(3),
                                 np.array([0.0, 0.0, g]), landed=False))
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE,
                                mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3), 0, "bus")
    for k in range(1, 1501):
        t = k * dt_us
        ep.update(t, snap())
        c = ep.active_command(t)
        body_z = rotation_from_quaternion(quaternion_from_euler_zxy(c.roll_rad, c.pitch_rad, yaw))[:, 2]
        a = c.thrust_normalized / 0.5 * g * body_z - np.array([0.0, 0.0, g])
        v = v + a * dt_us * 1e-6
        p = p + v * dt_us * 1e-6
        yaw += c.yaw_rate_radps * dt_us * 1e-6
    np.testing.assert_allclose(p, [0.0, 0.0, 2.0], atol=0.02)
    assert abs(yaw) < 0.01 and np.linalg.norm(v) < 0.02
