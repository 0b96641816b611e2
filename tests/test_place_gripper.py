"""The cargo hook over MAVLink: MAV_CMD_DO_GRIPPER as a flight stack takes it (COMMAND_LONG,
COMMAND_ACK, STATUSTEXT), and the load it lets go (vehicles.mav.gripper, vehicles.load)."""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from bridge.schemas.state import BodyState
from mission.lift.cascade import AttitudeCommand
from mission.lift.client import ClientConfig, Phase
from mission.lift.params import load_params
from mission.lift.place import PlaceClient, PlaceTable
from mission.lift.record import lift_record
from vehicles.load import LoadMode
from vehicles.mav import VehicleEndpoint, load_endpoint_config
from vehicles.mav.client import CommandStatus, VehicleClient

from mav_helpers import STEP_US
from mav_helpers import fly as fly_quadrotor

GRIPPER = mavlink.MAV_CMD_DO_GRIPPER
LOAD_AT = [0.3, 0.0, 0.038]


def fly(tmp_path, params: dict, steps: int, plan) -> tuple[VehicleClient, list[BodyState]]:
    """A quadrotor participant and a client in lockstep; ``plan(step, client)``."""
    client = VehicleClient(1)
    return client, fly_quadrotor(tmp_path, client, steps, lambda info, mav: plan(info.step, mav), params)


def test_gripper_release_is_acked_said_and_detaches_the_load_where_it_rests(tmp_path):
    def plan(k, mav):
        if k == 5:
            mav.release_gripper()
        if k == 20:
            mav.command_long(GRIPPER, 1, mavlink.GRIPPER_ACTION_GRAB)

    client, states = fly(tmp_path, {"load": {"position": LOAD_AT}}, 30, plan)
    release, grab = (r for r in client.results() if r.command == GRIPPER)
    assert release.status is CommandStatus.ACCEPTED and release.tries == 1
    assert release.updated_us - release.issued_us == 2 * STEP_US        # one step there, one back
    texts = [s.text for s in client.statustexts]
    assert "Gripper released" in texts
    # re-attaching a released load is not modelled: refused with its reason
    assert grab.status is CommandStatus.REFUSED and grab.result == mavlink.MAV_RESULT_DENIED
    assert any("grabbing a released load" in t for t in texts)
    modes = [s.load_mode for s in states]
    # sent at step 5, received and applied at step 6
    assert modes[:6] == [LoadMode.SETUP] * 6 and set(modes[6:]) == {LoadMode.DETACHED}
    np.testing.assert_array_equal(states[-1].load_position, LOAD_AT)


def test_a_vehicle_without_a_load_has_no_gripper(tmp_path):
    client, _ = fly(tmp_path, {}, 5, lambda k, mav: mav.release_gripper() if k == 0 else None)
    result = client.last(GRIPPER)
    assert result.status is CommandStatus.REFUSED and result.result == mavlink.MAV_RESULT_UNSUPPORTED
    assert "Gripper: none fitted" in [s.text for s in client.statustexts]


def test_a_refused_release_fails_the_placing_with_its_reason():
    """The lift mission's RELEASE phase against a vehicle without a hook (real MAVLink both ways)."""
    params = load_params()
    client = PlaceClient(params, params.experiments["exp1"], ClientConfig(target_system=1, max_total_thrust_n=20.0),
                         PlaceTable(drop_xy=(2.5, 0.0), body="rover1"))
    vehicle = VehicleEndpoint(load_endpoint_config(1, "quadrotor"))
    client.phase, client._release = Phase.RELEASE, client.mav.release_gripper()
    vehicle.receive(client.mav.take_frames(), 0, "bus")
    client.mav.receive(b"".join(vehicle.drain()), STEP_US)
    zero = np.zeros(3)
    row = lift_record(0.01, 20.0, Phase.RELEASE, 0, zero, zero, [2.5, 0.0, 0.015], zero, zero, np.nan, 0.035,
                      False, AttitudeCommand(0.0, 0.0, 0.0, 5.0, np.eye(3)), zero)
    client._advance(STEP_US, row)
    (event,) = client.take_events()
    assert (event.phase, event.event) == ("lift", "failed")
    assert event.detail["reason"] == f"the gripper release was refused (MAV_RESULT {mavlink.MAV_RESULT_UNSUPPORTED})"
    assert client.summary()["placed"] is False and client.summary()["place_failure"] == event.detail["reason"]
