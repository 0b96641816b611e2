"""The bundled lift-place scenario: a Hummingbird lifts the OctoRoACH rover on its cable,
carries it 2.5 m, sets it down, releases it over MAVLink, and the rover drives away.

The placement bound is physics, not this run (docs/lift.md "Placing the load"): hanging
below the quadrotor, the load lands where its swing has taken it. A point pendulum of
length l whose support moves rest to rest with acceleration a(t) swings afterwards with
amplitude |(1/omega) int a exp(-i omega t) dt| <= (1/omega^2) int |da/dt| dt, omega^2 >= g/l;
for the minimum-jerk carry (a: 0 -> a_max -> -a_max -> 0) that is at most 4 l a_max / g,
16 cm for 2.5 m in 6 s (the exact value for a support on the reference: 13 mm). The
placement error is at most that plus the quadrotor's own horizontal error at the
touchdown (its mocap, in the summary) and the averaged mocap noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import skyground
from bridge.schemas.keys import phase_key
from bridge.schemas.team import PhaseEvent
from mission.kit.minimum_jerk import minimum_jerk
from mission.lift.place import PlaceTable
from vehicles.load import LoadMode

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("lift-place")]  # one run for both tests
MOCAP_SIGMA_M = 1.0e-3     # lab profile (vehicles/realism.py): averaged over >= 30 samples


def carry_peak_acceleration(distance_m: float, duration_s: float) -> float:
    """a_max of the minimum-jerk carry, m/s^2 (10 / sqrt(3) d / T^2)."""
    t = np.linspace(0.0, duration_s, 2001)
    return max(abs(minimum_jerk(0.0, distance_m, duration_s, ti)[2]) for ti in t)


def residual_swing_m(distance_m: float, duration_s: float, cable_m: float, g: float = 9.81) -> float:
    """Exact swing amplitude of a point pendulum after its support's minimum-jerk move, m."""
    omega = math.sqrt(g / cable_m)
    t = np.linspace(0.0, duration_s, 20001)
    a = np.array([minimum_jerk(0.0, distance_m, duration_s, ti)[2] for ti in t])
    return float(abs(np.trapezoid(a * np.exp(-1j * omega * t), t)) / omega)


@pytest.fixture(scope="module")
def place_run(tmp_path_factory):
    events = []
    with skyground.open("lift-place", out=tmp_path_factory.mktemp("lift-place") / "run") as sim:
        while not sim.ended:
            sim.run_until(sim.t_s + 1.0)
            event = sim.latest(phase_key("lift"), None)
            if event is not None and (not events or events[-1] != event):
                events.append(event)
            rover = sim.latest("state/rover1", None)
        summary = sim.close()
    return summary, [PhaseEvent.decode(e) if isinstance(e, bytes) else e for e in events], rover


def test_the_rover_is_lifted_carried_placed_at_the_drop_point_and_released(place_run):
    summary, events, _ = place_run
    assert summary["completed"] and summary["error"] is None
    lift = summary["participants"]["lift"]
    assert lift["lifted"] and lift["placed"] and lift["place_failure"] is None
    assert lift["refused_commands"] == []
    # the bound: residual swing after the carry + the quadrotor's error at the touchdown
    plan = PlaceTable(drop_xy=(2.5, 0.0))
    a_max = carry_peak_acceleration(2.5, plan.carry_s)
    assert a_max == pytest.approx(10 / math.sqrt(3) * 2.5 / plan.carry_s**2, rel=1e-4)   # 0.40 m/s^2
    swing = 4 * 1.0 * a_max / 9.81                                    # 16 cm
    assert residual_swing_m(2.5, plan.carry_s, 1.0) <= swing          # 13 mm on the reference
    drop = np.array(lift["drop_xy_m"])
    placed = np.array(lift["placed_xy_m"])
    quad_error = float(np.linalg.norm(np.array(lift["touchdown"]["quad_xy"]) - drop))
    assert lift["placement_error_m"] == pytest.approx(float(np.linalg.norm(placed - drop)), abs=1e-6)
    assert lift["placement_error_m"] <= swing + quad_error + 3 * MOCAP_SIGMA_M
    # the vehicle's own account: released once, by the gripper, the load resting there
    quad = summary["participants"]["quad1"]["vehicles"]["quad1"]
    assert quad["load_released_s"] == pytest.approx(lift["t_placed_s"], abs=0.02)
    changes = [(c["from"], c["to"]) for c in quad["load_transitions"]["changes"]]
    assert changes[-1][1] == LoadMode.DETACHED.name and sum(to == "DETACHED" for _, to in changes) == 1
    np.testing.assert_allclose(quad["load_final_position_m"][:2], placed, atol=3 * MOCAP_SIGMA_M)
    assert quad["load_final_position_m"][2] == pytest.approx(0.015)   # at rest: half the rover's height
    # the phase on the bus: started, then done with the placement
    assert [e.event for e in events] == ["started", "done"] and {e.phase for e in events} == {"lift"}
    done = events[-1].detail
    assert done["placed_body"] == "rover1" and done["error_m"] == lift["placement_error_m"]
    assert done["drop_xy"] == [2.5, 0.0]


def test_the_placed_rover_is_free_and_drives_its_leg(place_run):
    summary, _, rover = place_run
    lift, leg = summary["participants"]["lift"], summary["participants"]["rover_leg"]
    rover_summary = summary["participants"]["rover1"]["vehicles"]["rover1"]
    assert rover_summary["set_down_s"] == pytest.approx(lift["t_placed_s"], abs=0.02)
    # it starts where the load was set down and drives north, the heading it kept (90 deg)
    np.testing.assert_allclose(leg["start_m"][:2], lift["placed_xy_m"], atol=3 * MOCAP_SIGMA_M)
    assert leg["refused_commands"] == []
    expected = 0.3 * 1.0 * (1.0 + 1.0)                                # a t_a (t_a + t_c)
    assert leg["driven_m"] == pytest.approx(expected, rel=0.05)
    np.testing.assert_allclose(np.subtract(leg["final_m"], leg["start_m"])[:2], [0.0, leg["driven_m"]],
                               atol=1e-3)
    assert rover.position[2] == 0.0 and rover.armed
