"""The bundled lift-pickup scenario: a Hummingbird with an empty hook flies to an OctoRoACH
rover resting 1.5 m away, grabs it over MAVLink, lifts it as in Experiment 1, carries it
2.5 m, places and releases it; the rover, carried from the quadrotor's hook report,
drives away once free.

The placement bound is lift-place's (tests/test_lift_place.py, docs/lift.md "Placing the
load"): the residual swing of the minimum-jerk carry, 4 l a_max / g, plus the quadrotor's
horizontal error at the touchdown and the averaged mocap noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import skyground
from bridge.schemas.keys import phase_key
from bridge.schemas.team import PhaseEvent
from mission.lift.place import PlaceTable
from vehicles.load import LoadMode

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("lift-pickup")]  # one run for the tests
MOCAP_SIGMA_M = 1.0e-3     # lab profile (vehicles/realism.py)
ROVER_AT = np.array([0.0, 0.0])
HALF_HEIGHT_M = 0.015      # the OctoRoACH's 3 cm / 2: the load's centre above the rover's origin


@pytest.fixture(scope="module")
def pickup_run(tmp_path_factory):
    events, rover_states, quad_states = [], [], []
    with skyground.open("lift-pickup", out=tmp_path_factory.mktemp("lift-pickup") / "run") as sim:
        while not sim.ended:
            sim.run_until(sim.t_s + 0.5)
            event = sim.latest(phase_key("lift"), None)
            if event is not None and (not events or events[-1] != event):
                events.append(event)
            rover_states.append(sim.latest("state/rover1", None))
            quad_states.append(sim.latest("state/quad1", None))
        summary = sim.close()
    events = [PhaseEvent.decode(e) if isinstance(e, bytes) else e for e in events]
    return summary, events, rover_states, quad_states


def test_the_grab_catches_the_rover_which_is_lifted_carried_and_placed(pickup_run):
    summary, events, _, _ = pickup_run
    assert summary["completed"] and summary["error"] is None
    lift = summary["participants"]["lift"]
    assert lift["refused_commands"] == [] and lift["place_failure"] is None
    # caught at the first grab, from above the rover (within the mission's 5 cm aim)
    assert lift["grabs"] == 1
    assert np.linalg.norm(np.subtract(lift["picked_up"]["quad_xy"], ROVER_AT)) <= PlaceTable((0, 0)).grab_aim_m
    quad = summary["participants"]["quad1"]["vehicles"]["quad1"]
    assert quad["hooked_body"] == "rover1"
    # the vehicle caught it in the step the mission's command arrived; the ACK came back a step later
    assert quad["load_grabbed_s"] == pytest.approx(lift["picked_up"]["t_s"] - 0.01, abs=1e-9)
    changes = [(c["from"], c["to"]) for c in quad["load_transitions"]["changes"]]
    assert changes[0] == (LoadMode.DETACHED.name, LoadMode.SETUP.name)    # caught with the cable slack
    assert changes[-1][1] == LoadMode.DETACHED.name                          # released at the drop point
    # the existing lift: Setup -> Pull -> Raise by the mission's guards, lifted, after the grab
    assert lift["lifted"] and quad["load_grabbed_s"] < lift["maneuver_start_s"] < lift["t_pull_s"] < lift["t_raise_s"]
    assert "raise" in quad["load_transitions"]["first_s"]
    # placed within lift-place's bound
    plan = PlaceTable(drop_xy=(2.5, 0.0))
    swing = 4 * 1.0 * (10 / math.sqrt(3) * 2.5 / plan.carry_s**2) / 9.81    # 16 cm
    drop = np.array(lift["drop_xy_m"])
    quad_error = float(np.linalg.norm(np.array(lift["touchdown"]["quad_xy"]) - drop))
    assert lift["placed"] and lift["placement_error_m"] <= swing + quad_error + 3 * MOCAP_SIGMA_M
    assert quad["load_final_position_m"][2] == pytest.approx(HALF_HEIGHT_M)
    assert [e.event for e in events] == ["started", "done"] and events[-1].detail["placed_body"] == "rover1"


def test_the_hooked_rover_is_carried_and_drives_only_once_set_down(pickup_run):
    summary, _, rover_states, quad_states = pickup_run
    lift, leg = summary["participants"]["lift"], summary["participants"]["rover_leg"]
    rover = summary["participants"]["rover1"]["vehicles"]["rover1"]
    quad = summary["participants"]["quad1"]["vehicles"]["quad1"]
    # carried from the step after the quadrotor reported it hooked, free at the release
    assert rover["carried_by"] == "quad1"
    assert rover["picked_up_s"] == pytest.approx(quad["load_grabbed_s"] + 0.01, abs=1e-9)
    assert rover["set_down_s"] == pytest.approx(lift["t_placed_s"], abs=0.02)
    # lifted and carried (from the lift's 'lifted' to the descent), the rover hangs 1 m up where the
    # quadrotor's load is (one bus step behind it)
    descent_s = lift["touchdown"]["t_s"] - PlaceTable((0, 0)).lower_s
    carried = [(r, q) for r, q in zip(rover_states, quad_states)
               if r is not None and lift["t_lifted_s"] <= r.t_us / 1e6 < descent_s]
    assert len(carried) >= 20
    assert all(not r.on_ground and abs(r.position[2] - 1.0) < 0.05 for r, _ in carried)   # h = 1 m
    for r, q in carried:
        assert q.load_position is not None
        assert np.linalg.norm(r.position + [0, 0, HALF_HEIGHT_M] - q.load_position) < 0.05   # 10 ms of motion
    # nothing drove it before it was set down; afterwards it drives its leg
    assert leg["started_s"] >= rover["set_down_s"] and leg["refused_commands"] == []
    assert leg["driven_m"] == pytest.approx(0.3 * 1.0 * (1.0 + 1.0), rel=0.05)
    assert rover["distance_m"] == pytest.approx(leg["driven_m"], abs=1e-6)


def test_a_pickup_out_of_reach_fails_with_the_vehicles_reason(tmp_path):
    # a hook whose reach (1 mm) the hovering quadrotor cannot hold: every grab is denied
    overrides = {"quad1.hook.reach_m": 0.001, "duration_s": 11.0}
    with skyground.open("lift-pickup", overrides=overrides, out=tmp_path / "run") as sim:
        sim.run()
        summary = sim.close()
    lift = summary["participants"]["lift"]
    assert lift["grabs"] == PlaceTable((0, 0)).grab_tries and lift["picked_up"] is None
    assert lift["place_failure"].startswith("the gripper grab was refused 3 times (Gripper: nothing in reach, rover1 ")
    assert "m aside" in lift["place_failure"] and not lift["placed"] and not lift["reached_lift_phase"]
    assert summary["participants"]["quad1"]["vehicles"]["quad1"]["hooked_body"] is None
    assert summary["participants"]["rover1"]["vehicles"]["rover1"].get("carried_by") is None
