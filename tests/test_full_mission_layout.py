"""The full mission's relay chain and altitude layers, from the bundled scenarios' own numbers.

Two rules the runs rely on (docs/full-mission.md, decisions 10 and 17), checked on every
``full-mission*`` scenario without flying it:

* the chain base - relay-1 - relay-2 of (3.26), with relay-1 on its springs alone (k4 = 0)
  and relay-2 pulled to its deployment reference, comes to rest with relay-2 within the
  sensor's vicinity (3.15) of every point of the sensing region, so (3.22) has an edge to
  the sensor wherever it roams in it;
* the relays' layer lies inside the workspace and at least the collision distance plus a
  margin above the mule's search ceiling, and the ceiling above the mule's floor.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bridge.scenario import load
from channel.params import load_rf
from mission.datamule.datamule_mission import Params as MuleParams
from mission.relays.learning_relay import Params as RelayParams
from mission.relays.obstacles import load_world
from mission.relays.springs import SpringGains, spring_acceleration

SCENARIOS = ("full-mission", "full-mission-loss", "full-mission-no-heavy")
# altitude-hold error allowed each side of a layer: the relays flew 1.430-1.463 m in their 1.45 m
# layer and the mule stayed at or below 1.060 m under its 1.1 m ceiling (full-mission, seed 0)
HOLD_MARGIN_M = 0.02


def _phase(scenario, name: str) -> dict:
    """The phase module's parameters of participant ``name`` (inside its role-taking wrapper)."""
    return next(p for p in scenario.participants if p.name == name).params["params"]


def _default(params_cls, field: str):
    return next(f.default for f in dataclasses.fields(params_cls) if f.name == field)


def _gains(relay: dict) -> SpringGains:
    return SpringGains(*(relay.get(k, _default(RelayParams, k)) for k in ("k2", "k3", "k4", "mu_r")))


def _rest(relay1: dict, relay2: dict, base: np.ndarray, step_s: float = 0.01, duration_s: float = 40.0):
    """Where the two relays come to rest under (3.26) as the scenario sets it up (double integrators)."""
    assert relay1["springs"] == ["base", "{relay-2}"] and relay2["springs"] == ["{relay-1}"]
    assert relay1.get("learn") is False and relay2.get("learn") is False
    assert relay1.get("deploy_reference") is None  # k4 = 0: springs only
    q = np.array([base + [0.3, -0.3], base + [0.6, -0.6]])  # both just off the base, as the pads are
    v = np.zeros_like(q)
    ref = np.array(relay2["deploy_reference"], dtype=float)
    g1, g2 = _gains(relay1), _gains(relay2)
    for _ in range(round(duration_s / step_s)):
        a = np.array([spring_acceleration(q[0], v[0], [base, q[1]], None, g1),
                      spring_acceleration(q[1], v[1], [q[0]], ref, g2)])
        v += a * step_s
        q += v * step_s
    assert np.abs(v).max() < 1e-3  # at rest
    return q


@pytest.mark.parametrize("name", SCENARIOS)
def test_relay_2_at_rest_covers_the_whole_sensing_region(name):
    scenario = load(name)
    world = load_world(_phase(scenario, "relay2")["world"])
    base = np.array(world.base, dtype=float)
    relay1, relay2 = _rest(_phase(scenario, "relay1"), _phase(scenario, "relay2"), base)
    planner = next(p for p in scenario.participants if p.name == "planner").params
    region = next(t for t in world.targets if t.name == planner["roles"]["sensor"]["target"])
    sensor_vicinity = load_rf(next(p for p in scenario.participants if p.name == "channel").params["rf"]).vicinity_m
    farthest = np.linalg.norm(relay2 - region.centre[:2]) + region.radius_m
    assert farthest <= sensor_vicinity - 0.3  # with room for the relay's own tracking error
    # the relays link by RSS alone (their vicinity is unbounded); the chain stays inside the workspace
    x0, x1, y0, y1 = world.workspace[:4]
    assert all(x0 <= x <= x1 and y0 <= y <= y1 for x, y in (relay1, relay2))


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_relays_layer_clears_the_mules_by_the_collision_distance(name):
    scenario = load(name)
    relays = {_phase(scenario, n)["height_m"] for n in ("relay1", "relay2")}
    assert len(relays) == 1
    relay_layer = relays.pop()
    assert _phase(scenario, "sensing")["relay_height_m"] == relay_layer  # its start rule waits there
    mule = _phase(scenario, "mule")
    floor = mule.get("min_height_m", _default(MuleParams, "min_height_m"))
    ceiling = mule["max_height_m"]
    assert floor <= mule["height_m"] <= ceiling  # the search starts inside its band
    collision_m = next(p for p in scenario.participants if p.name == "timeline").params["collision_distance_m"]
    assert relay_layer - ceiling >= collision_m + 2 * HOLD_MARGIN_M
    z_max = load_world(_phase(scenario, "relay1")["world"]).workspace[4]
    assert relay_layer + HOLD_MARGIN_M <= z_max


def test_the_timeline_reports_how_long_the_sensor_was_connected(tmp_path):
    from bridge.participant import StepInfo, in_process
    from bridge.schemas.clock import Message
    from bridge.schemas.keys import GRAPH_KEY
    from bridge.schemas.net import GraphReport
    from bridge.schemas.team import ROLES_KEY, PhaseEvent, Role, RoleAssignment, phase_key
    from mission.team import timeline

    nodes = ("base", "q0", "q1", "r0")
    roles = RoleAssignment(0, 0.0, "t", ("q0", "q1", "r0"), {}, ("q0", "q1", "r0"), True, "initial plan",
                           (Role("relay-1", "relay", "q0"), Role("relay-2", "relay", "q1"),
                            Role("sensor", "sensor", "r0")))

    def graph(k: int, sensor_linked: bool) -> bytes:
        c = np.zeros((4, 4), dtype=np.uint8)
        for a, b in ((0, 1), (1, 2)) + (((2, 3),) if sensor_linked else ()):
            c[a, b] = c[b, a] = 1
        return GraphReport(k * 10_000, nodes, c, 0, 0.0, np.zeros(4, dtype=np.uint16), 1).encode()

    # the sensing starts at step 1; the sensor is cut off, linked, cut off, then linked to the end
    linked = [False, False, True, False, True, True, True, True]
    steps = [[(ROLES_KEY, roles.encode())]] + [[(GRAPH_KEY, graph(k, s))] for k, s in enumerate(linked, start=1)]
    steps[1].append((phase_key("sensing"), PhaseEvent("sensor", "started", 0.01).encode()))
    mounted = in_process(timeline, "timeline", {"plots": False}, tmp_path)
    for k, messages in enumerate(steps):
        mounted.step(StepInfo(k, k * 10_000, 10_000), [Message("p", i, key, payload)
                                                       for i, (key, payload) in enumerate(messages)])
    t = mounted.finish(StepInfo(len(steps), len(steps) * 10_000, 10_000), [])
    assert t["c_min_deployed"] == pytest.approx(2 / 3)
    assert t["c_one_fraction_deployed"] == pytest.approx(5 / 8)
    assert t["c_one_from_s"] == pytest.approx(0.05)  # the last run of c = 1, not the first moment
