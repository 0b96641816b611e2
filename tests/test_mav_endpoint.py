"""VehicleEndpoint telemetry, commands, parameter protocol, ping/timesync."""

import math
import struct
from collections import Counter

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import call_in_fresh_interpreter
from bridge.geometry import quaternion_from_euler_zyx
from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.gcs import GroundStation
from vehicles.mav.telemetry import geodetic_from_enu

SYSID = 7
STEP_US = 10_000


def make(kind="quadrotor", **overrides):
    return VehicleEndpoint(load_endpoint_config(SYSID, kind, overrides))


def types(msgs):
    return [m.get_type() for m in msgs]


def run(ep, snap, t0_us, t1_us):
    for t in range(t0_us, t1_us, STEP_US):
        ep.update(t, snap)


def test_default_stream_rates_over_ten_sim_seconds():
    ep, gcs = make(), GroundStation()
    run(ep, VehicleSnapshot.at_rest(), 0, 10_000_000)
    counts = Counter(types(gcs.parse(ep.drain())))
    assert counts["HEARTBEAT"] == 10
    assert counts["SYS_STATUS"] == 10 and counts["EXTENDED_SYS_STATE"] == 10
    assert counts["ATTITUDE"] == 200
    assert counts["GLOBAL_POSITION_INT"] == 50
    assert counts["HIGHRES_IMU"] == 100 and counts["LOCAL_POSITION_NED"] == 100
    assert counts["ATTITUDE_TARGET"] == 20 and counts["HOME_POSITION"] == 5


def test_heartbeat_is_px4_quadrotor_and_rover():
    for kind, mav_type in (("quadrotor", mavlink.MAV_TYPE_QUADROTOR),
                           ("rover", mavlink.MAV_TYPE_GROUND_ROVER)):
        ep, gcs = make(kind), GroundStation()
        ep.update(0, VehicleSnapshot.at_rest())
        hb = [m for m in gcs.parse(ep.drain()) if m.get_type() == "HEARTBEAT"][0]
        assert hb.get_srcSystem() == SYSID and hb.get_srcComponent() == 1
        assert (hb.type, hb.autopilot) == (mav_type, mavlink.MAV_AUTOPILOT_PX4)
        assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        assert hb.custom_mode == FlightMode.AUTO_LOITER.custom_mode
        assert hb.system_status == mavlink.MAV_STATE_STANDBY


def moving_snapshot():
    q = quaternion_from_euler_zyx(0.1, -0.2, math.radians(30.0))  # ENU/FLU
    return VehicleSnapshot(np.array([3.0, 4.0, 5.0]), np.array([1.0, 2.0, -0.5]), q,
                           np.array([0.01, 0.02, 0.03]), np.array([0.0, 0.0, 9.81]),
                           landed=False, battery_voltage_v=11.1, battery_current_a=4.2,
                           battery_remaining=0.8)


def test_telemetry_values_are_ned_frd_and_sim_timed():
    ep, gcs = make(), GroundStation()
    t_us = 123_450_000
    ep.update(t_us, moving_snapshot())
    msgs = {m.get_type(): m for m in gcs.parse(ep.drain())}
    lp = msgs["LOCAL_POSITION_NED"]
    assert lp.time_boot_ms == 123_450
    assert (lp.x, lp.y, lp.z) == pytest.approx((4.0, 3.0, -5.0))
    assert (lp.vx, lp.vy, lp.vz) == pytest.approx((2.0, 1.0, 0.5))
    att = msgs["ATTITUDE"]
    assert (att.roll, att.pitch) == pytest.approx((0.1, 0.2), abs=1e-6)
    assert att.yaw == pytest.approx(math.radians(60.0), abs=1e-6)  # ENU 30 deg = NED 60 deg
    assert (att.rollspeed, att.pitchspeed, att.yawspeed) == pytest.approx((0.01, -0.02, -0.03))
    imu = msgs["HIGHRES_IMU"]
    assert imu.time_usec == t_us and imu.zacc == pytest.approx(-9.81)
    assert imu.pressure_alt == pytest.approx(1619.0 + 5.0)
    assert imu.abs_pressure == pytest.approx(1013.25 * (1 - 2.25577e-5 * 1624.0) ** 5.25588,
                                             rel=1e-6)
    gp = msgs["GLOBAL_POSITION_INT"]
    assert gp.relative_alt == 5000 and gp.alt == 1_624_000
    assert (gp.vx, gp.vy, gp.vz) == (200, 100, 50) and gp.hdg == 6000
    sys_status = msgs["SYS_STATUS"]
    assert (sys_status.voltage_battery, sys_status.current_battery,
            sys_status.battery_remaining) == (11100, 420, 80)
    assert msgs["EXTENDED_SYS_STATE"].landed_state == mavlink.MAV_LANDED_STATE_IN_AIR
    q = msgs["ATTITUDE_QUATERNION"]
    assert math.hypot(q.q1, q.q2, q.q3, q.q4) == pytest.approx(1.0)


def test_flat_earth_geodetic_closed_form():
    home = load_endpoint_config(1).home
    lat, lon, alt = geodetic_from_enu(np.array([0.0, 1000.0, 0.0]), home)
    # 1 km north at 35 deg latitude is 1000 / 110_950 deg (WGS-84 meridian arc, ~ 110.95 km/deg)
    assert lat - home.lat_deg == pytest.approx(1000.0 / 110_950.0, rel=1e-3)
    lat, lon, alt = geodetic_from_enu(np.array([1000.0, 0.0, 2.0]), home)
    assert lon - home.lon_deg == pytest.approx(1000.0 / (111_320.0 * math.cos(math.radians(35.0844))),
                                               rel=2e-3)
    assert alt == pytest.approx(1621.0)


def acks(msgs):
    return [(m.command, m.result) for m in msgs if m.get_type() == "COMMAND_ACK"]


def test_every_command_gets_an_ack_even_unsupported_ones():
    ep, gcs = make(), GroundStation()
    ep.update(0, VehicleSnapshot.at_rest())
    ep.drain()
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1), 10, "udp")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_SERVO, 1, 1500), 20, "udp")
    msgs = gcs.parse(ep.drain())
    assert acks(msgs) == [(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, mavlink.MAV_RESULT_UNSUPPORTED),
                          (mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_RESULT_UNSUPPORTED)]
    ack = [m for m in msgs if m.get_type() == "COMMAND_ACK"][0]
    assert (ack.target_system, ack.target_component) == (255, 190)


def test_commands_for_other_systems_are_ignored():
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.command_long(SYSID + 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    assert gcs.parse(ep.drain()) == [] and not ep.active_command(0).armed
    assert ep.counters.other_target == 1


def test_autopilot_version_on_both_requests():
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.command_long(0, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1,
                                target_component=0), 0, "udp")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_REQUEST_MESSAGE,
                                mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION), 0, "udp")
    msgs = gcs.parse(ep.drain())
    versions = [m for m in msgs if m.get_type() == "AUTOPILOT_VERSION"]
    assert len(versions) == 2
    assert versions[0].capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert versions[0].capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert [r for _, r in acks(msgs)] == [mavlink.MAV_RESULT_ACCEPTED] * 2


def test_set_message_interval_changes_the_sim_time_rate():
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                mavlink.MAVLINK_MSG_ID_ATTITUDE, 100_000), 0, "udp")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, -1), 0, "udp")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                mavlink.MAVLINK_MSG_ID_SERIAL_CONTROL, 1000), 0, "udp")
    run(ep, VehicleSnapshot.at_rest(), 0, 2_000_000)
    msgs = gcs.parse(ep.drain())
    counts = Counter(types(msgs))
    assert counts["ATTITUDE"] == 20 and counts["HIGHRES_IMU"] == 0
    assert [r for _, r in acks(msgs)] == [mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_ACCEPTED,
                                          mavlink.MAV_RESULT_UNSUPPORTED]
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
                                mavlink.MAVLINK_MSG_ID_ATTITUDE), 2_000_000, "udp")
    reply = [m for m in gcs.parse(ep.drain()) if m.get_type() == "MESSAGE_INTERVAL"]
    assert reply[0].interval_us == 100_000


def param_values(msgs):
    return {m.param_id: m for m in msgs if m.get_type() == "PARAM_VALUE"}


def test_param_list_read_and_set_with_bytewise_ints():
    ep, gcs = make(), GroundStation()
    ep.receive(gcs.frame(mavlink.MAVLink_param_request_list_message(SYSID, 1)), 0, "udp")
    values = param_values(gcs.parse(ep.drain()))
    assert {"SYS_AUTOSTART", "MAV_TYPE", "MAV_SYS_ID", "COM_OF_LOSS_T"} <= set(values)
    count = values["MAV_TYPE"].param_count
    assert count == len(values) and sorted(v.param_index for v in values.values()) == list(range(count))
    mav_type = values["MAV_TYPE"]
    assert mav_type.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", mav_type.param_value))[0] == 2
    assert struct.unpack("<i", struct.pack("<f", values["MAV_SYS_ID"].param_value))[0] == SYSID
    assert values["COM_OF_LOSS_T"].param_value == pytest.approx(1.0)

    ep.receive(gcs.frame(mavlink.MAVLink_param_request_read_message(
        SYSID, 1, b"COM_OF_LOSS_T", -1)), 0, "udp")
    ep.receive(gcs.frame(mavlink.MAVLink_param_request_read_message(SYSID, 1, b"", 0)), 0, "udp")
    read = gcs.parse(ep.drain())
    assert [m.param_id for m in read] == ["COM_OF_LOSS_T", "MAV_SYS_ID"]

    ep.receive(gcs.frame(mavlink.MAVLink_param_set_message(
        SYSID, 1, b"COM_OF_LOSS_T", 2.5, mavlink.MAV_PARAM_TYPE_REAL32)), 0, "udp")
    echo = gcs.parse(ep.drain())
    assert echo[0].param_id == "COM_OF_LOSS_T" and echo[0].param_value == pytest.approx(2.5)
    assert ep.params.get("COM_OF_LOSS_T") == 2.5


def test_param_set_refuses_nan_and_out_of_range_and_echoes_old_value():
    ep, gcs = make(), GroundStation()
    for value in (math.nan, math.inf, 99.0):
        ep.receive(gcs.frame(mavlink.MAVLink_param_set_message(
            SYSID, 1, b"COM_OF_LOSS_T", value, mavlink.MAV_PARAM_TYPE_REAL32)), 0, "udp")
        msgs = gcs.parse(ep.drain())
        texts = msgs[:-1]  # a text over 50 characters comes in chunks (MAVLink 2 id/chunk_seq)
        assert types(msgs) == ["STATUSTEXT"] * len(texts) + ["PARAM_VALUE"]
        assert [m.chunk_seq for m in texts] == list(range(len(texts)))
        assert len({m.id for m in texts}) == 1 and (len(texts) == 1) == (texts[0].id == 0)
        text = "".join(m.text for m in texts)
        assert texts[0].severity == mavlink.MAV_SEVERITY_WARNING and "COM_OF_LOSS_T" in text
        assert msgs[-1].param_value == pytest.approx(1.0)
    assert ep.params.get("COM_OF_LOSS_T") == 1.0 and ep.counters.rejected_params == 3


def test_mission_list_is_empty_and_ping_timesync_use_sim_time():
    ep, gcs = make(), GroundStation()
    t_us = 5_000_000
    ep.receive(gcs.frame(mavlink.MAVLink_mission_request_list_message(SYSID, 1, 0)), t_us, "udp")
    ep.receive(gcs.frame(mavlink.MAVLink_ping_message(42, 9, 0, 0)), t_us, "udp")
    ep.receive(gcs.frame(mavlink.MAVLink_timesync_message(0, 777)), t_us, "udp")
    msgs = gcs.parse(ep.drain())
    assert types(msgs) == ["MISSION_COUNT", "PING", "TIMESYNC"]
    assert msgs[0].count == 0
    assert (msgs[1].time_usec, msgs[1].seq, msgs[1].target_system) == (42, 9, 255)
    assert (msgs[2].tc1, msgs[2].ts1) == (t_us * 1000, 777)


def session() -> bytes:
    """Every frame a vehicle sends in 2 s of sim time with an ARM at 0.5 s."""
    ep, gcs = make(), GroundStation()
    out = []
    for t in range(0, 2_000_000, STEP_US):
        if t == 500_000:
            ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), t, "bus")
        ep.update(t, moving_snapshot())
        ep.active_command(t)
        out.extend(ep.drain())
    return b"".join(out)


def test_outputs_are_the_same_bytes_in_another_process():
    here = session()
    assert here and here == call_in_fresh_interpreter("test_mav_endpoint", "session")


def test_snapshot_rejects_nan_and_bad_shapes_and_telemetry_saturates():
    with pytest.raises(ValueError, match="position_m"):
        VehicleSnapshot(np.array([0.0, math.nan, 0.0]), np.zeros(3), np.array([1.0, 0, 0, 0]),
                        np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="attitude_q"):
        VehicleSnapshot(np.zeros(3), np.zeros(3), np.zeros(4), np.zeros(3), np.zeros(3))
    fast = VehicleSnapshot(np.zeros(3), np.array([0.0, 500.0, 0.0]), np.array([1.0, 0, 0, 0]),
                           np.zeros(3), np.zeros(3))
    ep, gcs = make(), GroundStation()
    ep.update(0, fast)
    gp = [m for m in gcs.parse(ep.drain()) if m.get_type() == "GLOBAL_POSITION_INT"][0]
    assert gp.vx == 32767  # int16 cm/s saturates instead of crashing the vehicle


def test_snapshot_batch_gives_each_vehicle_its_own_snapshot_and_checks_every_row():
    from vehicles.mav.types import ARRAY_ROWS

    rng = np.random.default_rng(3)
    for count in (3, ARRAY_ROWS + 2):  # snapshot by snapshot, and as arrays
        position, velocity, rate, force = (rng.normal(size=(count, 3)) for _ in range(4))
        q = rng.normal(size=(count, 4))
        q /= np.linalg.norm(q, axis=1)[:, None]
        landed = np.arange(count) % 2 == 0
        battery = {"battery_voltage_v": rng.uniform(11, 12, count), "battery_current_a": rng.uniform(3, 5, count),
                   "battery_remaining": rng.uniform(0, 1, count)}
        batch = VehicleSnapshot.batch(position, velocity, q, rate, force, landed, battery)
        for i, snapshot in enumerate(batch):
            one = VehicleSnapshot(position[i], velocity[i], q[i], rate[i], force[i], landed=bool(landed[i]),
                                  **{name: float(values[i]) for name, values in battery.items()})
            assert repr(snapshot) == repr(one)
            assert type(snapshot.landed) is bool and type(snapshot.battery_remaining) is float
            for name in ("position_ned_m", "velocity_ned_mps", "attitude_q_ned_frd", "angular_rate_frd_radps",
                         "specific_force_frd_mps2"):  # the telemetry's frames, the same bits either way
                assert getattr(snapshot, name).tobytes() == getattr(one, name).tobytes(), name
        assert batch[1].position_ned_m.tolist() == [position[1, 1], position[1, 0], -position[1, 2]]
        assert math.isnan(VehicleSnapshot.batch(position, velocity, q, rate, force, landed)[1].battery_voltage_v)
        bad = velocity.copy()
        bad[2, 1] = math.inf
        with pytest.raises(ValueError, match="velocity_mps must be finite"):
            VehicleSnapshot.batch(position, bad, q, rate, force, landed)
        skew = q.copy()
        skew[1] *= 1.01
        with pytest.raises(ValueError, match="unit quaternion"):
            VehicleSnapshot.batch(position, velocity, skew, rate, force, landed)
        with pytest.raises(ValueError, match=r"must have shape \("):
            VehicleSnapshot.batch(position[:, :2], velocity, q, rate, force, landed)
