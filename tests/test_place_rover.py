"""A rover carried as a quadrotor's load: it refuses to drive until released and at rest,
then drives from where it was set down (vehicles.rover_carried)."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

import skyground
from bridge.scenario import ScenarioError
from bridge.schemas.state import BodyKind, BodyState
from vehicles.mav import FlightMode
from vehicles.load import LoadMode
from vehicles.mav.client import CommandStatus
from vehicles.rover_carried import Carriage

SCENARIO = """
seed = 1
step_s = 0.01
duration_s = 20.0

[[participants]]
name = "quad1"
module = "vehicles.quadrotor_participant"
params = {{ system_id = 1, position = [0.0, 0.0, 0.0], timeseries = false, load = {{ body = "rover1", position = [{x}, 0.0, 0.015] }} }}

[[participants]]
name = "rover1"
module = "vehicles.rover_participant"
params = {{ system_id = 2, position = [0.3, 0.0, 0.0], yaw_deg = 90.0, timeseries = false, carried_by = "quad1" }}
"""
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def open_run(tmp_path, x=0.3):
    path = tmp_path / "carried.toml"
    path.write_text(SCENARIO.format(x=x))
    return skyground.open(path, out=tmp_path / "run")


def test_a_carried_rover_refuses_to_arm_and_drives_once_released(tmp_path):
    with open_run(tmp_path) as sim:
        rover, quad = sim.mavlink("rover1"), sim.mavlink("quad1")
        ticket = rover.arm()
        sim.step(5)
        assert rover.last(ARM).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        assert any("carried by quad1" in s.text for s in rover.statustexts)
        while not rover.result(ticket).done:       # refused at every retry while carried
            sim.step(10)
        assert rover.result(ticket).status is CommandStatus.REFUSED and rover.result(ticket).tries == 5
        rover.arm(force=True)                      # forced: armed, in OFFBOARD, streaming ...
        for _ in range(60):
            rover.rover_setpoint(sim.steps * 10_000, 0.5, 0.0)
            if rover.last(ARM).accepted and rover.last(mavlink.MAV_CMD_DO_SET_MODE) is None:
                rover.set_mode(FlightMode.OFFBOARD)
            sim.step()
        assert rover.last(ARM).accepted and rover.last(mavlink.MAV_CMD_DO_SET_MODE).accepted
        # ... and still no wheel turns while it hangs from the hook
        np.testing.assert_allclose(sim.state("rover1").position, [0.3, 0.0, 0.0], atol=1e-12)
        quad.release_gripper()
        for _ in range(150):
            rover.rover_setpoint(sim.steps * 10_000, 0.5, 0.0)
            sim.step()
        assert quad.last(mavlink.MAV_CMD_DO_GRIPPER).accepted
        position = sim.state("rover1").position
        # set down free where it rested, then drove along the heading it kept (90 deg: north)
        assert position[1] > 0.1 and abs(position[0] - 0.3) < 1e-6
        summary = sim.close()
    rover_summary = summary["participants"]["rover1"]["vehicles"]["rover1"]
    assert rover_summary["carried_by"] == "quad1" and 2.5 < rover_summary["set_down_s"] < 3.5


def test_a_load_that_starts_away_from_its_rover_is_an_error(tmp_path):
    with pytest.raises((skyground.api.RunFailed, ScenarioError, ValueError), match="starts 0.2 m from"):
        with open_run(tmp_path, x=0.5) as sim:
            sim.step(3)


def carrier_state(load_z, load_vz, mode):
    """The carrier's state with its load at (1, 2, load_z) moving up at load_vz."""
    return BodyState(BodyKind.QUADROTOR, 0, np.array([1.0, 2.0, 2.0]), np.zeros(3), np.array([1.0, 0, 0, 0]),
                     np.zeros(3), np.zeros(3), True, False, 1, load_position=np.array([1.0, 2.0, load_z]),
                     load_velocity=np.array([0.0, 0.0, load_vz]), load_mode=mode)


def test_a_rover_released_in_the_air_is_free_only_once_it_rests():
    carriage = Carriage("quad1", 0.015, np.array([1.0, 2.0, 0.0]))
    carriage.pose(carrier_state(0.015, 0.0, LoadMode.SETUP), 0)         # at rest, on the hook
    assert not carriage.free
    position, _ = carriage.pose(carrier_state(0.8, 0.0, LoadMode.RAISE), 10_000)
    np.testing.assert_allclose(position, [1.0, 2.0, 0.785])            # the load's centre less h / 2
    carriage.pose(carrier_state(0.5, -2.4, LoadMode.DETACHED), 20_000)  # released, falling
    assert not carriage.free and "carried by quad1" in carriage.arming_refusal()
    position, velocity = carriage.pose(carrier_state(0.015, 0.0, LoadMode.DETACHED), 30_000)
    assert carriage.free and carriage.free_t_us == 30_000 and carriage.arming_refusal() is None
    np.testing.assert_allclose(position, [1.0, 2.0, 0.0])
