"""Pure endpoint, no processes: the mission protocol, offboard position targets,
takeoff minimum altitude, chunked STATUSTEXT, FTP NAK, capability and geofence bits."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.gcs import GroundStation

SYSID = 7
RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def make(kind="quadrotor", **params):
    return VehicleEndpoint(load_endpoint_config(SYSID, kind, {"params": params} if params else {}))


def item(seq, command=mavlink.MAV_CMD_NAV_WAYPOINT, x=350844000, y=-1066504000, z=3.0,
         frame=RELATIVE, mission_type=0):
    return mavlink.MAVLink_mission_item_int_message(SYSID, 1, seq, frame, command, 0, 1, 0.0, 0.0,
                                                    0.0, math.nan, x, y, z, mission_type)


def send(ep, gcs, msg, t_us=0):
    ep.receive(msg if isinstance(msg, bytes) else gcs.frame(msg), t_us, "udp")
    return gcs.parse(ep.drain())


def of(msgs, kind):
    return [m for m in msgs if m.get_type() == kind]


def upload(ep, gcs, items, mission_type=0):
    msgs = send(ep, gcs, mavlink.MAVLink_mission_count_message(SYSID, 1, len(items), mission_type))
    requested = [m.seq for m in of(msgs, "MISSION_REQUEST_INT")]
    acks = []
    for it in items:
        msgs = send(ep, gcs, it)
        requested += [m.seq for m in of(msgs, "MISSION_REQUEST_INT")]
        acks += of(msgs, "MISSION_ACK")
    return requested, acks


def test_upload_download_clear_for_mission_fence_and_rally():
    ep, gcs = make(), GroundStation()
    plan = [item(0, mavlink.MAV_CMD_NAV_TAKEOFF), item(1), item(2), item(3, mavlink.MAV_CMD_NAV_LAND)]
    requested, acks = upload(ep, gcs, plan)
    assert requested == [0, 1, 2, 3]
    assert [(a.type, a.mission_type, a.target_system) for a in acks] == [(mavlink.MAV_MISSION_ACCEPTED, 0, 255)]
    msgs = send(ep, gcs, mavlink.MAVLink_mission_request_list_message(SYSID, 1, 0))
    assert of(msgs, "MISSION_COUNT")[0].count == 4
    back = send(ep, gcs, mavlink.MAVLink_mission_request_int_message(SYSID, 1, 2, 0))
    assert (back[0].seq, back[0].x, back[0].y, back[0].z) == (2, 350844000, -1066504000, 3.0)
    assert of(send(ep, gcs, mavlink.MAVLink_mission_request_int_message(SYSID, 1, 9, 0)),
              "MISSION_ACK")[0].type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    fence = [item(i, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mission_type=1) for i in range(3)]
    for it in fence:
        it.param1 = 3.0  # vertex count
    assert upload(ep, gcs, fence, 1)[1][0].type == mavlink.MAV_MISSION_ACCEPTED
    rally = [item(0, mavlink.MAV_CMD_NAV_RALLY_POINT, mission_type=2)]
    assert upload(ep, gcs, rally, 2)[1][0].type == mavlink.MAV_MISSION_ACCEPTED
    assert {t: len(p) for t, p in ep.missions.plans.items()} == {0: 4, 1: 3, 2: 1}
    # a rally point in a mission plan is refused as PX4 does (unsupported command)
    _, acks = upload(ep, gcs, [item(0, mavlink.MAV_CMD_NAV_RALLY_POINT)])
    assert acks[0].type == mavlink.MAV_MISSION_UNSUPPORTED and len(ep.missions.mission) == 4
    msgs = send(ep, gcs, mavlink.MAVLink_mission_clear_all_message(SYSID, 1, 1))
    assert of(msgs, "MISSION_ACK")[0].type == mavlink.MAV_MISSION_ACCEPTED
    assert len(ep.missions.plans[1]) == 0 and len(ep.missions.mission) == 4
    send(ep, gcs, mavlink.MAVLink_mission_clear_all_message(SYSID, 1, mavlink.MAV_MISSION_TYPE_ALL))
    assert all(len(p) == 0 for p in ep.missions.plans.values())


def test_upload_rerequests_duplicates_and_silence_then_times_out():
    ep, gcs = make(), GroundStation()
    send(ep, gcs, mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 0))
    assert [m.seq for m in of(send(ep, gcs, item(0)), "MISSION_REQUEST_INT")] == [1]
    assert [m.seq for m in of(send(ep, gcs, item(0)), "MISSION_REQUEST_INT")] == [1]  # duplicate
    assert [m.seq for m in of(send(ep, gcs, item(2)), "MISSION_REQUEST_INT")] == [1]  # skip
    repeats = []
    for t in range(0, 4_000_000, 10_000):
        ep.update(t, VehicleSnapshot.at_rest())
        msgs = gcs.parse(ep.drain())
        repeats += [m.seq for m in of(msgs, "MISSION_REQUEST_INT")]
        acks = of(msgs, "MISSION_ACK")
        if acks:
            break
    assert repeats == [1] * 5 and acks[0].type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert ep.missions.mission == []


def test_set_current_and_item_errors():
    ep, gcs = make(), GroundStation()
    upload(ep, gcs, [item(0), item(1)])
    msgs = send(ep, gcs, mavlink.MAVLink_mission_set_current_message(SYSID, 1, 1))
    assert of(msgs, "MISSION_CURRENT")[0].seq == 1 and ep.missions.current == 1
    msgs = send(ep, gcs, mavlink.MAVLink_mission_set_current_message(SYSID, 1, 5))
    assert of(msgs, "STATUSTEXT") and of(msgs, "MISSION_CURRENT")[0].seq == 1
    _, acks = upload(ep, gcs, [item(0, frame=mavlink.MAV_FRAME_LOCAL_NED)])
    assert acks[0].type == mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    _, acks = upload(ep, gcs, [item(0, z=math.nan)])
    assert acks[0].type == mavlink.MAV_MISSION_INVALID_PARAM7
    msgs = send(ep, gcs, mavlink.MAVLink_mission_count_message(SYSID, 1, 10_000, 0))
    assert of(msgs, "MISSION_ACK")[0].type == mavlink.MAV_MISSION_NO_SPACE
    assert len(ep.missions.mission) == 2  # the stored plan survives refused uploads


def test_mission_mode_needs_a_mission():
    ep, gcs = make(), GroundStation()
    ep.update(0, VehicleSnapshot.at_rest())
    msgs = send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 4))
    assert of(msgs, "COMMAND_ACK")[0].result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert ep.commander.mode is not FlightMode.AUTO_MISSION


def test_takeoff_below_minimum_is_raised_to_mis_takeoff_alt():
    ep, gcs = make(), GroundStation()
    ep.update(0, VehicleSnapshot.at_rest())
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    home_alt = ep.config.home.alt_m
    msgs = send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0,
                                          home_alt + 1.0))
    assert of(msgs, "COMMAND_ACK")[0].result == mavlink.MAV_RESULT_ACCEPTED
    assert any("minimum takeoff altitude: 2.50" in m.text for m in of(msgs, "STATUSTEXT"))
    assert ep.navigator.hold_target().position_m[2] == 2.5


def test_long_statustext_is_chunked_with_one_id():
    ep, gcs = make(), GroundStation()
    text = "x" * 50 + "y" * 50 + "z" * 7
    ep.statustext(mavlink.MAV_SEVERITY_INFO, text)
    ep.statustext(mavlink.MAV_SEVERITY_INFO, "short")
    ep.statustext(mavlink.MAV_SEVERITY_INFO, "a" * 100)
    msgs = gcs.parse(ep.drain())
    assert [(m.id, m.chunk_seq) for m in msgs] == [(1, 0), (1, 1), (1, 2), (0, 0), (2, 0), (2, 1), (2, 2)]
    assert "".join(m.text for m in msgs[:3]) == text and msgs[6].text == ""


def test_ftp_gets_a_nak_and_capabilities_are_honest():
    ep, gcs = make(), GroundStation()
    request = bytearray(251)
    request[0:2] = (41).to_bytes(2, "little")
    request[3] = 4  # OpenFileRO
    msgs = send(ep, gcs, mavlink.MAVLink_file_transfer_protocol_message(0, SYSID, 1, list(request)))
    nak = bytes(of(msgs, "FILE_TRANSFER_PROTOCOL")[0].payload)
    assert int.from_bytes(nak[0:2], "little") == 42 and nak[3] == 129 and nak[4] == 1 and nak[5] == 4
    caps = {}
    for kind in ("quadrotor", "rover"):
        e = make(kind)
        m = send(e, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1))
        caps[kind] = of(m, "AUTOPILOT_VERSION")[0].capabilities
    assert not caps["quadrotor"] & mavlink.MAV_PROTOCOL_CAPABILITY_FTP
    assert caps["quadrotor"] & mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    assert caps["quadrotor"] & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert not caps["rover"] & mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    ep.update(0, VehicleSnapshot.at_rest())
    status = of(gcs.parse(ep.drain()), "SYS_STATUS")[0]
    bit = mavlink.MAV_SYS_STATUS_GEOFENCE
    assert status.onboard_control_sensors_present & status.onboard_control_sensors_enabled \
        & status.onboard_control_sensors_health & bit


def _offboard_with(ep, gcs, msg):
    ep.update(0, VehicleSnapshot.at_rest(yaw_rad=math.pi / 2))
    send(ep, gcs, msg)
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, 1, 6))
    assert ep.commander.mode is FlightMode.OFFBOARD
    return ep.active_command(10_000)


def test_position_and_velocity_targets_command_the_right_way():
    gcs = GroundStation()
    # position 1 m north (ENU +y) with yaw north (NED 0): the vehicle pitches/rolls toward +y
    ep = make()
    up = _offboard_with(ep, gcs, mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b100111111000, 1.0, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0.0, 0))
    assert up.thrust_normalized > ep.params.get("MPC_THR_HOVER")  # climbing to 2 m
    assert up.pitch_rad > 0.0 and abs(up.roll_rad) < 1e-9  # heading +y, so forward is north
    # velocity east (ENU +x) with heading north: bank right (FLU roll > 0 tilts thrust to -y, east)
    ep = make()
    cmd = _offboard_with(ep, gcs, mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b100111000111, 0, 0, 0, 0.0, 1.0, 0.0, 0, 0, 0, 0.0, 0))
    assert cmd.roll_rad > 0.0 and abs(cmd.pitch_rad) < 1e-9
    # NaN and body-frame positions are refused with a STATUSTEXT
    ep = make()
    for msg in (mavlink.MAVLink_set_position_target_local_ned_message(
                    0, SYSID, 1, 1, 0b110111111000, math.inf, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
                mavlink.MAVLink_set_position_target_local_ned_message(
                    0, SYSID, 1, mavlink.MAV_FRAME_BODY_NED, 0b110111111000, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
                mavlink.MAVLink_set_position_target_global_int_message(
                    0, SYSID, 1, mavlink.MAV_FRAME_GLOBAL_INT, 0b110111111000, 2**31 - 1, 0, 0, 0, 0, 0,
                    0, 0, 0, 0, 0)):
        assert of(send(ep, gcs, msg), "STATUSTEXT")
    assert ep.counters.rejected_setpoints == 3 and ep.counters.internal_errors == 0
    assert np.isfinite(ep.active_command(0).thrust_normalized)


def test_rover_velocity_setpoint_steers_along_it_and_holds_speed():
    gcs = GroundStation()
    east = mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b110111000111, 0, 0, 0, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0)
    north = mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b110111000111, 0, 0, 0, 1.0, 0.0, 0.0, 0, 0, 0, 0, 0)
    ep = make("rover")
    ep.update(0, VehicleSnapshot.at_rest())  # heading east
    send(ep, gcs, east)
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, 1, 6))
    cmd = ep.active_command(0)
    assert cmd.forward_accel_mps2 == ep.params.get("GND_MAX_ACC") and cmd.turn_rate_radps == 0.0
    send(ep, gcs, north)
    cmd = ep.active_command(0)
    assert cmd.turn_rate_radps > 0.0 and abs(cmd.forward_accel_mps2) < 1e-9  # turn left first


def test_random_mission_setpoint_ftp_and_command_frames_never_break_the_vehicle():
    rng = np.random.default_rng(17)
    ep, gcs = make(), GroundStation()
    specials = [math.nan, math.inf, -math.inf, 0.0, 1.0, -1.0, 1e9, 3.0]

    def f():
        return float(specials[rng.integers(len(specials))]) if rng.random() < 0.5 else float(rng.normal(0, 5))

    def i(lo, hi):
        return int(rng.integers(lo, hi))

    makers = [
        lambda: mavlink.MAVLink_mission_count_message(SYSID, 1, i(0, 700), i(0, 256)),
        lambda: mavlink.MAVLink_mission_item_int_message(
            SYSID, 1, i(0, 6), i(0, 20), [16, 20, 21, 22, 17, 19, 178, 5100, 999][i(0, 9)], 0, 1,
            f(), f(), f(), f(), i(-2**31, 2**31), i(-2**31, 2**31), f(), i(0, 3)),
        lambda: mavlink.MAVLink_mission_request_int_message(SYSID, 1, i(0, 65536), i(0, 256)),
        lambda: mavlink.MAVLink_mission_request_list_message(SYSID, 1, i(0, 256)),
        lambda: mavlink.MAVLink_mission_set_current_message(SYSID, 1, i(0, 65536)),
        lambda: mavlink.MAVLink_mission_clear_all_message(SYSID, 1, i(0, 256)),
        lambda: mavlink.MAVLink_set_position_target_local_ned_message(
            0, SYSID, 1, i(0, 22), i(0, 65536), f(), f(), f(), f(), f(), f(), f(), f(), f(), f(), f()),
        lambda: mavlink.MAVLink_set_position_target_global_int_message(
            0, SYSID, 1, i(0, 22), i(0, 65536), i(-2**31, 2**31), i(-2**31, 2**31), f(), f(), f(), f(),
            f(), f(), f(), f(), f()),
        lambda: mavlink.MAVLink_command_long_message(
            SYSID, 1, [192, 20, 300, 224, 22, 21, 176][i(0, 7)], 0, f(), f(), f(), f(), f(), f(), f()),
        lambda: mavlink.MAVLink_command_int_message(
            SYSID, 1, i(0, 22), 192, 0, 0, f(), f(), f(), f(), i(-2**31, 2**31), i(-2**31, 2**31), f()),
        lambda: mavlink.MAVLink_file_transfer_protocol_message(0, SYSID, 1, [i(0, 256) for _ in range(251)]),
    ]
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    for step in range(3000):
        t = step * 10_000
        ep.update(t, VehicleSnapshot.at_rest(np.array([0.0, 0.0, 1.0])) if step % 2 else VehicleSnapshot.at_rest())
        ep.receive(gcs.frame(makers[i(0, len(makers))]()), t, "udp")
        cmd = ep.active_command(t)
        assert all(math.isfinite(v) for v in (cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rate_radps,
                                               cmd.thrust_normalized))
        assert 0.0 <= cmd.thrust_normalized <= 1.0
        gcs.parse(ep.drain())
    assert ep.counters.internal_errors == 0
    assert ep.counters.rejected_setpoints > 100


def test_velocity_integral_builds_under_a_steady_error_in_position_offboard_only():
    gcs = GroundStation()
    ep = make()
    below = VehicleSnapshot(np.array([0.0, 0.0, 1.9]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]),
                            np.zeros(3), np.array([0.0, 0.0, 9.81]), landed=False)
    target = mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b110111111000, 0.0, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)
    ep.update(0, below)
    send(ep, gcs, target)
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, 1, 6))
    thrusts = []
    for step in range(1, 101):
        t = step * 10_000
        ep.receive(gcs.frame(target), t, "udp")
        ep.update(t, below)
        thrusts.append(ep.active_command(t).thrust_normalized)
    # P part constant (same error, zero velocity); the integral adds 2.0 * 0.1 m/s * 1 s = 0.2 m/s^2
    hover = ep.params.get("MPC_THR_HOVER")
    assert thrusts[-1] - thrusts[0] == pytest.approx(0.2 * 0.99 / 9.81 * hover, rel=0.02)
    send(ep, gcs, gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 3))  # Hold: P only
    ep.update(101 * 10_000, below)
    held = [ep.active_command(t).thrust_normalized for t in (1_020_000, 2_000_000)]
    assert held[0] == held[1]


def _waypoint_east(east_m, param4=math.nan, param2=0.0):
    from vehicles.mav.mission_protocol import MissionItem
    from vehicles.mav.telemetry import geodetic_from_enu
    home = load_endpoint_config(SYSID, "quadrotor", {}).home
    lat, lon, _ = geodetic_from_enu(np.array([east_m, 0.0, 0.0]), home)
    return MissionItem(0, RELATIVE, mavlink.MAV_CMD_NAV_WAYPOINT, 1, 0.0, param2, 0.0, param4,
                       int(round(lat * 1e7)), int(round(lon * 1e7)), 3.0, 0), home


def _fly_heading(mode, param4=math.nan, seconds=3.0):
    """Navigator yaw setpoints (deg ENU) each 10 ms, heading north at (0, 0, 3), waypoint 10 m east."""
    from vehicles.mav.navigator import Navigator
    item, home = _waypoint_east(10.0, param4)
    nav = Navigator(lambda name, default: {"MPC_YAW_MODE": mode}.get(name, default), home)
    here = VehicleSnapshot.at_rest(np.array([0.0, 0.0, 3.0]), yaw_rad=math.pi / 2)
    nav.start_mission([item], 0, here)
    targets = [nav.target(k * 10_000, here) for k in range(int(seconds * 100) + 1)]
    return [math.degrees(t.yaw_rad) for t in targets], targets


def test_mission_heading_turns_toward_the_waypoint_at_mpc_yawrauto_max():
    yaw, _ = _fly_heading(0)
    assert yaw[0] == pytest.approx(90.0, abs=1e-6) and yaw[100] == pytest.approx(45.0, abs=1e-6) and yaw[200] == pytest.approx(0.0, abs=1e-6)
    assert yaw[-1] == pytest.approx(0.0, abs=1e-6)  # east, toward the waypoint, and stays there
    fixed, _ = _fly_heading(5)
    assert max(abs(y - 90.0) for y in fixed) < 1e-9  # MPC_YAW_MODE 5: heading kept
    south, _ = _fly_heading(0, param4=180.0, seconds=5.0)  # the item's yaw (deg NED) wins, rate-limited too
    assert south[100] == pytest.approx(135.0, abs=1e-6) and south[-1] == pytest.approx(-90.0, abs=1e-6)
    home_ward, _ = _fly_heading(1)  # towards home: at home already, so locked
    assert max(abs(y - 90.0) for y in home_ward) < 1e-9


def test_yaw_first_turns_over_the_leg_start_then_goes():
    yaw, targets = _fly_heading(4)
    assert all(t.position_m[0] == 0.0 for t in targets[:200])  # turning: hold the leg start
    assert targets[-1].position_m[0] > 0.1 and targets[-1].velocity_mps[0] > 0.1  # then goes east
    assert yaw[-1] == pytest.approx(0.0, abs=1e-6)


def test_leg_reference_speeds_up_at_mpc_acc_hor_and_stops_on_the_waypoint():
    _, targets = _fly_heading(5, seconds=12.0)
    east = np.array([t.position_m[0] for t in targets])
    speed = np.array([t.velocity_mps[0] for t in targets])
    accel = np.diff(speed) / 0.01
    assert accel.max() <= 3.0 + 1e-9  # MPC_ACC_HOR
    assert np.diff(accel[accel > 0]).max() <= 4.0 * 0.01 + 1e-9  # MPC_JERK_AUTO while speeding up
    assert speed.max() <= 5.0 + 1e-9 and np.all(np.diff(east) >= 0.0)  # MPC_XY_CRUISE, no going back
    assert east[-1] == pytest.approx(10.0, abs=0.01) and speed[-1] == 0.0  # 1e-7 deg of rounding
