"""VehicleClient against real vehicles in process: handshakes, refusals, timeouts, telemetry.

The vehicle is the quadrotor participant (physics, endpoint, the bus's one-step delivery)
or a bare VehicleEndpoint; the client never sees a wall clock, only the step's sim time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.client import CommandStatus, VehicleClient
from vehicles.mav.codec import new_parser, parse_datagram

from mav_helpers import STEP_US, fly

ARM, SET_MODE = mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_DO_SET_MODE


def test_arm_and_offboard_handshake_reaches_offboard_armed_and_climbs(tmp_path):
    client = VehicleClient(1)

    def plan(info, mav):
        mav.attitude_setpoint(info.t_us, 0.0, 0.0, yaw_rate=0.0, thrust=0.6)
        arm = mav.last(ARM)
        if arm is None and info.t_us >= 100_000:
            mav.arm()
        elif arm is not None and arm.accepted and mav.last(SET_MODE) is None:
            mav.set_mode(FlightMode.OFFBOARD)

    states = fly(tmp_path, client, 150, plan)
    arm, mode = client.last(ARM), client.last(SET_MODE)
    assert arm.accepted and arm.tries == 1 and arm.result == mavlink.MAV_RESULT_ACCEPTED
    assert arm.updated_us - arm.issued_us == 2 * STEP_US  # one step there, one step back
    assert mode.accepted and mode.tries == 1
    assert client.armed and client.mode is FlightMode.OFFBOARD  # from the vehicle's HEARTBEAT
    assert "Armed by external command" in [s.text for s in client.statustexts]
    assert states[-1].armed and states[-1].position[2] > 0.3  # thrust 0.6 > hover: it climbs


def test_refused_commands_report_their_result_and_temporary_refusals_are_retried(tmp_path):
    client = VehicleClient(1, retry_s=0.2, max_tries=3)
    tickets = {}

    def plan(info, mav):
        if info.step == 1:
            tickets["servo"] = mav.command_long(mavlink.MAV_CMD_DO_SET_SERVO, 1, 1500)
            tickets["manual"] = mav.set_mode(FlightMode.MANUAL)  # not available: TEMPORARILY_REJECTED
            tickets["bad_arm"] = mav.command_long(ARM, 7.0)  # param1 neither 0 nor 1: DENIED
        if info.step == 2:
            tickets["takeoff"] = mav.takeoff(1.0)  # disarmed: TEMPORARILY_REJECTED...

    fly(tmp_path, client, 120, plan)
    servo, manual, bad_arm = (client.result(tickets[k]) for k in ("servo", "manual", "bad_arm"))
    assert (servo.status, servo.result, servo.tries) == (
        CommandStatus.REFUSED, mavlink.MAV_RESULT_UNSUPPORTED, 1)
    assert (bad_arm.status, bad_arm.result, bad_arm.tries) == (
        CommandStatus.REFUSED, mavlink.MAV_RESULT_DENIED, 1)
    # retried every 0.2 s of sim time, refused for good after the third refusal
    assert (manual.status, manual.result, manual.tries) == (
        CommandStatus.REFUSED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED, 3)
    assert manual.updated_us - manual.issued_us == 2 * 200_000 + 2 * STEP_US
    assert client.result(tickets["takeoff"]).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert not client.armed


def test_offboard_refused_until_setpoints_stream_then_accepted_on_a_retry(tmp_path):
    client = VehicleClient(1, retry_s=0.3)

    def plan(info, mav):
        if info.step == 1:
            mav.set_mode(FlightMode.OFFBOARD)  # no setpoint yet: PX4 refuses
        if info.t_us >= 100_000:
            mav.attitude_setpoint(info.t_us, 0.0, 0.0, yaw_rate=0.0, thrust=0.0)

    fly(tmp_path, client, 60, plan)
    mode = client.last(SET_MODE)
    assert mode.accepted and mode.tries == 2
    assert [a.result for a in client.acks if a.command == SET_MODE] == [
        mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_ACCEPTED]


def test_a_vehicle_that_never_answers_times_out_after_the_bounded_retries():
    client = VehicleClient(7, retry_s=0.5, max_tries=4)
    parser, sent = new_parser(), []
    arm = disarm = None
    for k in range(450):
        t_us = k * STEP_US
        client.receive(b"", t_us)
        if k == 10:
            arm = client.arm()
            disarm = client.disarm()  # the same MAV_CMD: waits for the arm to be done
        sent += [(t_us, m) for m in parse_datagram(parser, client.take_frames()).messages]
    assert all(m.get_type() == "COMMAND_LONG" and m.target_system == 7 for _, m in sent)
    arms = [(t, m.confirmation) for t, m in sent if m.param1 == 1.0]
    assert arms == [(100_000 + i * 500_000, i) for i in range(4)]  # confirmation counts resends
    result = client.result(arm)
    assert (result.status, result.result, result.tries) == (CommandStatus.TIMED_OUT, None, 4)
    assert result.updated_us == 100_000 + 4 * 500_000
    disarms = [t for t, m in sent if m.param1 == 0.0]
    assert disarms[0] == result.updated_us and len(disarms) == 4
    assert client.result(disarm).status is CommandStatus.TIMED_OUT


def test_telemetry_decodes_to_what_the_vehicle_sent(tmp_path):
    client = VehicleClient(1)
    seen = {"position": [], "attitude": [], "imu": []}

    def plan(info, mav):
        mav.attitude_setpoint(info.t_us, 0.05, -0.03, yaw_rate=0.2, thrust=0.62)
        if info.step == 1:
            mav.arm()
            mav.request_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 50.0)
        if info.step == 5:
            mav.set_mode(FlightMode.OFFBOARD)
        for name, value in (("position", mav.local_position), ("attitude", mav.attitude), ("imu", mav.imu)):
            if value is not None and value.t_us == info.t_us:
                seen[name].append(value)

    states = {s.t_us: s for s in fly(tmp_path, client, 200, plan)}
    assert client.heartbeat.mav_type == mavlink.MAV_TYPE_QUADROTOR
    assert client.last(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL).accepted
    moving = [p for p in seen["position"] if np.linalg.norm(states[p.time_boot_ms * 1000].velocity) > 0.1]
    assert len(moving) > 5
    for p in seen["position"]:
        truth = states[p.time_boot_ms * 1000]  # ENU, the mocap state of the same instant
        np.testing.assert_allclose(p.position_m, truth.position, atol=1e-5)  # float32 on the wire
        np.testing.assert_allclose(p.velocity_mps, truth.velocity, atol=1e-5)
    turned = 0
    for a in seen["attitude"]:
        truth = states[a.time_boot_ms * 1000]
        assert abs(float(np.dot(a.attitude_q, truth.attitude_q))) == pytest.approx(1.0, abs=1e-6)
        np.testing.assert_allclose(a.angular_rate_radps, truth.angular_rate, atol=1e-5)
        turned += truth.angular_rate[2] > 0.05  # FLU yaw rate up, as commanded
    assert turned > 5 and len(seen["attitude"]) > 2 * len(seen["position"])  # 50 Hz vs 10 Hz
    resting = seen["imu"][0]  # before arming: the accelerometer reads +g up, in FLU
    np.testing.assert_allclose(resting.specific_force_mps2, [0.0, 0.0, 9.81], atol=1e-4)


def test_setpoints_reach_the_vehicle_as_the_enu_flu_values_sent():
    quad = VehicleEndpoint(load_endpoint_config(3, "quadrotor"))
    client = VehicleClient(3)
    client.attitude_setpoint(0, 0.1, -0.2, yaw=1.0, yaw_rate=0.3, thrust=0.6)
    client.arm()
    client.set_mode(FlightMode.OFFBOARD)
    quad.receive(client.take_frames(), 0, "bus")
    cmd = quad.active_command(0)
    assert cmd.armed and cmd.mode is FlightMode.OFFBOARD
    assert (cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad) == pytest.approx((0.1, -0.2, 1.0))
    assert (cmd.yaw_rate_radps, cmd.thrust_normalized) == pytest.approx((0.3, 0.6))
    # without a yaw rate the vehicle turns toward the heading sent
    client.attitude_setpoint(10_000, 0.0, 0.0, yaw=0.5, yaw_rate=None, thrust=0.5)
    quad.update(10_000, VehicleSnapshot.at_rest(yaw_rad=0.0))
    quad.receive(client.take_frames(), 10_000, "bus")
    assert quad.active_command(10_000).yaw_rate_radps == pytest.approx(2.8 * 0.5)  # MC_YAW_P
    with pytest.raises(ValueError):
        client.attitude_setpoint(0, 0.0, 0.0, yaw=None, yaw_rate=None)

    rover = VehicleEndpoint(load_endpoint_config(4, "rover"))
    client = VehicleClient(4)
    client.rover_setpoint(0, forward_accel=0.4, turn_rate=-0.25)
    client.arm()
    client.set_mode(FlightMode.OFFBOARD)
    rover.receive(client.take_frames(), 0, "bus")
    cmd = rover.active_command(0)
    assert cmd.mode is FlightMode.OFFBOARD and rover.counters.rejected_setpoints == 0
    assert (cmd.forward_accel_mps2, cmd.turn_rate_radps) == pytest.approx((0.4, -0.25))
    assert not math.isnan(cmd.forward_accel_mps2)


def _endpoint_stream(steps: int, signed: bool = False) -> list[bytes]:
    """What a bare quadrotor endpoint sends in ``steps`` bus steps, armed from step 1: every
    stream at its PX4 rate, COMMAND_ACKs and STATUSTEXTs (the frames of one step joined);
    ``signed``: every frame signed (MAVLink 2 signing, 13 more bytes a frame)."""
    signing = {"signing": {"secret_key_hex": "ab" * 32, "sign_outgoing": True}} if signed else {}
    quad = VehicleEndpoint(load_endpoint_config(1, "quadrotor", signing))
    pilot = VehicleClient(1)
    stream = []
    for k in range(steps):
        t_us = k * STEP_US
        if k == 1:
            pilot.arm()
        quad.receive(pilot.take_frames(), t_us, "bus")
        quad.update(t_us, VehicleSnapshot.at_rest(np.array([1.0, 2.0, 0.0]), yaw_rad=0.3))
        stream.append(b"".join(quad.drain()))
    return stream


@pytest.mark.parametrize("signed", [False, True])
def test_the_client_decodes_what_a_full_parse_would_and_skips_the_rest_unread(signed):
    from vehicles.mav.client_telemetry import DECODERS, Imu, LocalPosition

    stream = _endpoint_stream(120, signed)
    everything = [m for data in stream for m in parse_datagram(new_parser(), data).messages]
    unread = {m.get_type() for m in everything} - set(DECODERS)
    assert {"ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "VFR_HUD"} <= unread  # streamed, never read
    client, values, oracle = VehicleClient(1), [], []
    for k, data in enumerate(stream):
        values += client.receive(data, k * STEP_US)
        oracle += _decoded_by_a_full_parse(data, k * STEP_US)
    assert repr(values) == repr(oracle) and len(values) > 40
    assert client.armed and [a.command for a in client.acks] == [ARM] and client.imu is not None

    narrow = VehicleClient(1, telemetry=(LocalPosition,))  # reads positions only
    for k, data in enumerate(stream):
        narrow.receive(data, k * STEP_US)
    assert narrow.imu is None and narrow.attitude is None and narrow.battery is None
    assert repr(narrow.local_position) == repr(client.local_position)
    assert narrow.armed and any("Armed" in s.text for s in narrow.statustexts)  # always decoded
    with pytest.raises(ValueError, match="telemetry takes"):
        VehicleClient(1, telemetry=(Imu, int))


def _decoded_by_a_full_parse(data: bytes, t_us: int) -> list:
    from vehicles.mav.client_telemetry import DECODERS

    return [DECODERS[m.get_type()](m, t_us) for m in parse_datagram(new_parser(), data).messages
            if m.get_type() in DECODERS]


def test_bytes_that_are_not_whole_frames_are_parsed_as_a_full_parse_would():
    frames = _endpoint_stream(1)[0]  # HEARTBEAT, SYS_STATUS, ... of step 0
    cut = len(frames) - 5
    for junk in (b"\x00" + frames, frames + b"\xfd\x09", frames[:cut], frames[:7] + frames):
        values = VehicleClient(1).receive(junk, 0)
        assert repr(values) == repr(_decoded_by_a_full_parse(junk, 0))
    assert VehicleClient(1).receive(b"\x00" + frames, 0)[0].mav_type == mavlink.MAV_TYPE_QUADROTOR
