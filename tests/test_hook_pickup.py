"""Hooking at run time: a quadrotor's empty hook catches a rover over MAVLink
(MAV_CMD_DO_GRIPPER grab, vehicles.hook), the rover is carried from the quadrotor's
``hook/<quad>`` report and refuses to drive until it is set down free."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.params import ParamError
from bridge.foxglove_channels import FoxgloveView
from foxglove_helpers import decode
from bridge.participant import StepInfo, in_process
from bridge.schemas.clock import Message
from bridge.schemas.hook import HookReport, hook_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyKind, BodyState
from vehicles import quadrotor_participant, rover_participant
from vehicles.load import LoadMode
from vehicles.mav.client import CommandStatus, VehicleClient
from vehicles.params import load_rover_params

STEP_US = 10_000
GRIPPER = mavlink.MAV_CMD_DO_GRIPPER
HALF_HEIGHT_M = 0.5 * load_rover_params().height_m
HOOK = {"cable_length_m": 1.0, "carryable": ["rover1", "spare"]}


def rover_state(t_us: int, position, velocity=(0.0, 0.0, 0.0)) -> Message:
    body = BodyState(BodyKind.ROVER, t_us, np.array(position, float), np.array(velocity, float), system_id=2)
    return Message("rover1", t_us // STEP_US, state_key("rover1"), body.encode())


def hook_and_grab(tmp_path, quad_at, rover_at, grab_at=(3,), steps=8, rover_velocity=(0.0, 0.0, 0.0), others=()):
    """A hooked quadrotor in lockstep with a client that sends GRAB at the steps
    ``grab_at``, the rover's state (and the messages ``others``) on the bus every step; the
    client, the quad's states and its hook reports."""
    client = VehicleClient(1)
    quad = in_process(quadrotor_participant, "quad1", {"system_id": 1, "timeseries": False,
                                                       "position": list(quad_at), "hook": HOOK}, tmp_path, STEP_US)
    to_vehicle: list[Message] = []
    to_client, states, reports = b"", [], []
    try:
        for k in range(steps):
            info = StepInfo(k, k * STEP_US, STEP_US)
            quad.step(info, to_vehicle + [rover_state(info.t_us, rover_at, rover_velocity), *others])
            out = quad.context.take_outbox()[2]
            quad.context.run_deferred()
            client.receive(to_client, info.t_us)
            if k in grab_at:
                client.command_long(GRIPPER, 1, mavlink.GRIPPER_ACTION_GRAB)
            frames = client.take_frames()
            to_vehicle = [Message("mission", k, client.in_key, frames)] if frames else []
            to_client = b"".join(payload for _, key, payload in out if key == client.out_key)
            states += [BodyState.decode(payload) for _, key, payload in out if key == state_key("quad1")]
            reports += [HookReport.decode(payload) for _, key, payload in out if key == hook_key("quad1")]
    finally:
        quad.close()
    return client, states, reports


def test_grab_within_reach_catches_the_rover_as_a_slack_load(tmp_path):
    # the quadrotor 0.05 m aside and 0.8 m above the rover: inside the capture region
    client, states, reports = hook_and_grab(tmp_path, [0.05, 0.0, 0.8], [0.0, 0.0, 0.0])
    grab = client.last(GRIPPER)
    assert grab.status is CommandStatus.ACCEPTED
    assert "Gripper grabbed rover1" in [s.text for s in client.statustexts]
    # before the grab: an empty hook, no load in the state; sent at step 3, applied at step 4
    assert all(s.load_position is None and s.load_mode == -1 for s in states[:4])
    assert [r.body for r in reports[:4]] == [""] * 4 and {r.body for r in reports[4:]} == {"rover1"}
    caught = states[4]
    assert caught.load_mode == LoadMode.SETUP and caught.cable_tension_n == 0.0
    np.testing.assert_allclose(caught.load_position, [0.0, 0.0, HALF_HEIGHT_M], atol=1e-12)
    np.testing.assert_allclose(reports[4].load_position, caught.load_position)


@pytest.mark.parametrize(("quad_at", "why"), [
    ([0.3, 0.0, 0.8], "rover1 0.3 m aside"),      # beyond the 0.1 m reach
    ([0.0, 0.05, 1.5], "rover1 1.4"),            # 1.4x m away: the 1 m cable does not reach down
    ([0.0, 0.05, 0.01], "rover1 not below"),     # the hook beside the rover, not above it
])
def test_grab_out_of_reach_is_denied_with_the_reason(tmp_path, quad_at, why):
    client, states, reports = hook_and_grab(tmp_path, quad_at, [0.0, 0.0, 0.0], steps=6)
    grab = client.last(GRIPPER)
    assert grab.status is CommandStatus.REFUSED and grab.result == mavlink.MAV_RESULT_DENIED
    texts = [s.text for s in client.statustexts]
    assert any(t.startswith("Gripper: nothing in reach, ") and why in t for t in texts), texts
    assert all(s.load_position is None for s in states) and {r.body for r in reports} == {""}


def test_a_moving_rover_is_not_caught(tmp_path):
    client, _, _ = hook_and_grab(tmp_path, [0.0, 0.0, 0.8], [0.0, 0.0, 0.0], steps=6, rover_velocity=(0.2, 0, 0))
    assert client.last(GRIPPER).status is CommandStatus.REFUSED
    assert "Gripper: nothing in reach, rover1 moving" in [s.text for s in client.statustexts]


@pytest.mark.parametrize(("mode", "caught"), [(LoadMode.SETUP, False), (LoadMode.DETACHED, True)])
def test_a_body_another_participants_hook_holds_is_not_caught(tmp_path, mode, caught):
    # heavy, a quadrotor of another participant, reports rover1 on its hook (Setup: held on a
    # slack cable) or released there (Detached): only a released body may be caught again
    held = HookReport(0, "rover1", int(mode), np.array([0.0, 0.0, HALF_HEIGHT_M]), np.zeros(3))
    client, _, reports = hook_and_grab(tmp_path, [0.0, 0.0, 0.8], [0.0, 0.0, 0.0], steps=6,
                                       others=[Message("heavy", 0, hook_key("heavy"), held.encode())])
    texts = [t.text for t in client.statustexts]
    assert (client.last(GRIPPER).status is CommandStatus.ACCEPTED) is caught
    assert ("Gripper grabbed rover1" in texts) is caught
    assert ("Gripper: nothing in reach, rover1 on a hook" in texts) is not caught
    assert (reports[-1].body == "rover1") is caught


def test_two_hooks_of_one_participant_grabbing_one_rover_in_one_step_catch_it_once(tmp_path):
    # two quadrotors 0.08 m apart, both above the rover, send GRAB in the same step
    quads = in_process(quadrotor_participant, "quad", {"system_id": 1, "count": 2, "timeseries": False,
                                                       "positions": [[-0.04, 0.0, 0.8], [0.04, 0.0, 0.8]],
                                                       "hook": HOOK}, tmp_path, STEP_US)
    clients = [VehicleClient(1), VehicleClient(2)]
    to_vehicle, to_client, reports = [], [b"", b""], []
    try:
        for k in range(6):
            info = StepInfo(k, k * STEP_US, STEP_US)
            quads.step(info, to_vehicle + [rover_state(info.t_us, [0.0, 0.0, 0.0])])
            out = quads.context.take_outbox()[2]
            quads.context.run_deferred()
            to_vehicle = []
            for i, client in enumerate(clients):
                client.receive(to_client[i], info.t_us)
                if k == 2:
                    client.command_long(GRIPPER, 1, mavlink.GRIPPER_ACTION_GRAB)
                frames = client.take_frames()
                if frames:
                    to_vehicle.append(Message(f"mission{i}", k, client.in_key, frames))
                to_client[i] = b"".join(payload for _, key, payload in out if key == client.out_key)
            reports.append({key: HookReport.decode(payload).body for _, key, payload in out if key.startswith("hook/")})
    finally:
        quads.close()
    statuses = [client.last(GRIPPER).status for client in clients]
    assert statuses == [CommandStatus.ACCEPTED, CommandStatus.REFUSED]
    assert "Gripper: nothing in reach, rover1 on a hook" in [t.text for t in clients[1].statustexts]
    assert reports[-1] == {hook_key("quad-0"): "rover1", hook_key("quad-1"): ""}


def test_a_hook_and_a_load_on_one_vehicle_are_refused(tmp_path):
    with pytest.raises(ParamError, match="hook"):
        in_process(quadrotor_participant, "quad1", {"hook": HOOK, "load": {"position": [0.0, 0.0, 0.038]}},
                   tmp_path, STEP_US)


def test_a_hooked_rover_follows_its_load_refuses_to_drive_and_is_free_after_the_release(tmp_path):
    rover = in_process(rover_participant, "rover1", {"system_id": 2, "timeseries": False, "yaw_deg": 90.0},
                       tmp_path, STEP_US)
    client = VehicleClient(2)
    start = np.array([0.0, 0.0, HALF_HEIGHT_M])
    lifted = start + [0.0, 0.0, 0.5]

    def report(k: int, body: str, mode: LoadMode, at, velocity=(0.0, 0.0, 0.0)) -> list[Message]:
        r = HookReport(k * STEP_US, body, int(mode), np.array(at, float), np.array(velocity, float))
        return [Message("quad1", k, hook_key("quad1"), r.encode())]

    plan = {**{k: report(k, "", LoadMode.DETACHED, [0.0, 0.0, 0.0]) for k in range(0, 2)},
            **{k: report(k, "rover1", LoadMode.SETUP, start) for k in range(2, 4)},
            **{k: report(k, "rover1", LoadMode.RAISE, lifted, (0.0, 0.0, 0.1)) for k in range(4, 20)},
            **{k: report(k, "rover1", LoadMode.DETACHED, start + [1.0, 0.0, 0.0]) for k in range(20, 90)}}
    states, to_client, to_rover = [], b"", []
    try:
        for k in range(90):
            info = StepInfo(k, k * STEP_US, STEP_US)
            rover.step(info, to_rover + plan[k])
            out = rover.context.take_outbox()[2]
            rover.context.run_deferred()
            client.receive(to_client, info.t_us)
            if k == 10:
                client.arm()
            frames = client.take_frames()
            to_rover = [Message("mission", k, client.in_key, frames)] if frames else []
            to_client = b"".join(payload for _, key, payload in out if key == client.out_key)
            states += [BodyState.decode(payload) for _, key, payload in out if key == state_key("rover1")]
        summary = rover.finish(StepInfo(90, 90 * STEP_US, STEP_US), [])
    finally:
        rover.close()
    # on the hook the rover is where its load is, its origin half its height below the centre
    np.testing.assert_allclose(states[10].position, lifted - [0.0, 0.0, HALF_HEIGHT_M], atol=1e-12)
    assert not states[10].on_ground
    # carried: arming is refused (the client retries it), "Arming denied: carried by quad1: ..."
    assert not any(s.armed for s in states[:21])
    assert any("carried by quad1" in s.text for s in client.statustexts)
    np.testing.assert_allclose(states[-1].position, [1.0, 0.0, 0.0], atol=1e-12)
    # released and at rest: free where the load lies; the client's retry of the arm is accepted
    arm = client.last(mavlink.MAV_CMD_COMPONENT_ARM_DISARM)
    assert arm.status is CommandStatus.ACCEPTED and arm.tries == 2 and states[-1].armed
    rover1 = summary["vehicles"]["rover1"]
    assert rover1["carried_by"] == "quad1" and rover1["picked_up_s"] == 0.02 and rover1["set_down_s"] == 0.2


def test_the_hook_report_round_trips_and_is_valid_json_in_the_recording():
    report = HookReport(30_000, "rovers-1", int(LoadMode.RAISE), np.array([1.0, 2.0, 0.5]), np.array([0.0, 0.1, 0.2]))
    back = HookReport.decode(report.encode())
    assert (back.t_us, back.body, back.load_mode) == (30_000, "rovers-1", LoadMode.RAISE)
    np.testing.assert_array_equal(back.load_position, report.load_position)
    messages = FoxgloveView(0).messages(30_000, [Message("quad1", 0, hook_key("quad1"), report.encode())])
    (m,) = [m for m in messages if m.channel.topic == "/bus/hook/quad1"]
    # validated against the channel's JSON Schema by the helper
    decoded = decode(m.channel.schema_name, m.channel.schema_encoding, m.channel.schema_data,
                     m.channel.message_encoding, m.data)
    assert decoded == {"t_us": 30_000, "body": "rovers-1", "load_mode": 2, "load_position": [1.0, 2.0, 0.5],
                       "load_velocity": [0.0, 0.1, 0.2]}
