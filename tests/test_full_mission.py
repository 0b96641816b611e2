"""The full mission in process: every phase takes its role at run time, a re-plan hands a
relay's role over, and the timeline writes its fields and its map.

The roles come from a scripted planner (tests/team_script.py) standing in the bundled
scenario's planner: these tests are about what the phases do with the roles.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from bridge.local_bus import LocalBus
from bridge.scenario import ParticipantSpec, apply_overrides, check_parameters, load
from bridge.schemas.net import GraphReport
from mission.team.measures import CollisionCounter, team_connectivity_index

FLEET = ["heavy", "quads-0", "quads-1", "quads-2", "quads-3", "rover", "spare"]
# the role parameters the roles planner sends (docs/coalition.md, Roles)
ROLES = {"lifter": {"kind": "lift", "vehicle": "heavy",
                    "params": {"drop": [0.9, -0.3, 0.0], "pickup": "rover", "load_mass_kg": 0.035}},
         "relay-1": {"kind": "relay", "vehicle": "quads-0", "params": {"index": 1}},
         "relay-2": {"kind": "relay", "vehicle": "quads-1", "params": {"index": 2}},
         "mule": {"kind": "mule", "vehicle": "quads-2", "params": {"base": "base"}},
         "sensor": {"kind": "sensor", "vehicle": "rover", "params": {"target": "tau1"}}}
REPLAN_S = 2.5
REPLAN = {**ROLES, "relay-2": {"kind": "relay", "vehicle": "quads-3", "params": {"index": 2}}}


def scripted(scenario, revisions):
    """``scenario`` with its planner replaced by one publishing ``revisions``, and relay-2
    deployed at once (in the scenario it waits for the lift's done, ~32 s in)."""
    def replaced(p):
        if p.name == "planner":
            return ParticipantSpec("planner", "team_script", {"fleet": FLEET, "revisions": revisions})
        if p.name == "relay2":
            return dataclasses.replace(p, params={k: v for k, v in p.params.items() if k != "start_after"})
        return p
    return dataclasses.replace(scenario, participants=tuple(replaced(p) for p in scenario.participants))


@pytest.mark.slow
def test_the_bundled_scenarios_name_no_vehicle_for_a_role():
    for name in ("full-mission", "full-mission-loss", "full-mission-no-heavy"):
        scenario = load(name)
        check_parameters(scenario)
        for spec in scenario.participants:
            if spec.module == "mission.team.role_taker":
                assert not set(json.dumps(spec.params["params"]).replace('"', " ").split()) & set(FLEET), spec.name


def _planned_roles(name):
    from bridge.params import params_class, parse_params
    from mission.coalition import planner

    spec = next(p for p in load(name).participants if p.name == "planner")
    return {r.name: r.vehicle for r in parse_params(params_class(planner), spec.params).derived().team.assignment.roles}


@pytest.mark.slow
def test_the_fleet_without_the_best_lifter_gives_another_team():
    bundled = _planned_roles("full-mission")
    assert bundled == {"lifter": "heavy", "relay-1": "quads-0", "relay-2": "quads-1", "mule": "quads-2",
                       "sensor": "rover"}
    # the loss variant cuts quads-1's battery: it must be a relay there (the planner is deterministic)
    assert _planned_roles("full-mission-loss") == bundled
    assert _planned_roles("full-mission-no-heavy") == {"lifter": "quads-0", "relay-1": "quads-1", "relay-2": "quads-2",
                                                       "mule": "quads-3", "sensor": "rover"}


def test_the_team_index_is_3_24_of_the_teams_own_graph():
    # base - r1 - s connected, r2 alone, idle q linked to everyone: c of {base, r1, r2, s} = 2/3
    nodes = ("base", "r1", "r2", "s", "q")
    c = np.zeros((5, 5), dtype=np.uint8)
    for a, b in ((0, 1), (1, 3), (4, 0), (4, 1), (4, 2), (4, 3)):
        c[a, b] = c[b, a] = 1
    graph = GraphReport(0, nodes, c, 4, 1.0, np.zeros(5, dtype=np.uint16), 1)
    assert team_connectivity_index(graph, ["base", "r1", "r2", "s"]) == pytest.approx(2 / 3)
    assert team_connectivity_index(graph, ["base", "r1", "s"]) == 1.0
    assert team_connectivity_index(graph, ["base", "gone"]) == 0.0  # a radio the channel lost


def test_a_collision_is_counted_once_per_approach():
    counter = CollisionCounter(0.3)
    for gap in (1.0, 0.2, 0.1, 0.5, 0.25):  # two approaches
        counter.observe({"a": np.zeros(3), "b": np.array([gap, 0.0, 0.0]), "c": np.array([5.0, 0.0, 0.0])})
    assert counter.count == 2 and counter.pairs == {("a", "b"): 2}
    assert counter.closest_m == pytest.approx(0.1) and counter.closest_pair == ("a", "b")


@pytest.fixture(scope="module")
def full_mission(tmp_path_factory):
    out = tmp_path_factory.mktemp("full-mission")
    # 6 s: the relays take off 0-3 s, the lifter takes off and starts the lift at ~4 s
    scenario = scripted(apply_overrides(load("full-mission"), ["duration_s=6.0"]), [
        {"roles": ROLES},
        {"at_s": REPLAN_S, "roles": REPLAN, "lost": {"quads-1": "silent for 1 s"}, "reason": "quads-1 lost"}])
    outcome = LocalBus(scenario, out).run()
    assert outcome.error is None, outcome.error
    return out, json.loads((out / "summary.json").read_text())["participants"]


@pytest.mark.slow
def test_each_phase_flies_the_vehicle_its_role_names(full_mission):
    out, parts = full_mission
    taking = {name: parts[name]["role_taking"] for name in ("lift", "relay1", "sensing", "sensor_data", "mule")}
    # the sensing waits for the placement; the store and the mule are mounted and wait in their modules
    assert {n: t["vehicle"] for n, t in taking.items()} == {
        "lift": "heavy", "relay1": "quads-0", "sensing": None, "sensor_data": "rover", "mule": "quads-2"}
    assert taking["sensing"]["state"] == "waiting for lift done"
    quads = {**parts["quads"]["vehicles"], **parts["heavy"]["vehicles"]}
    for quad in ("heavy", "quads-0"):
        assert quads[quad]["max_altitude_m"] > 0.5 and quads[quad]["armed_time_s"] > 4.0, quad
    assert quads["quads-2"]["armed_time_s"] == 0  # the mule waits for the sensing to end
    assert parts["spare"]["vehicles"]["spare"]["distance_m"] == 0
    # the chain: the lift phase started, the sensing and the mule wait for it
    phases = parts["timeline"]["phases"]
    assert phases["lift"]["event"] == "started" and "sensing" not in phases and "mule" not in phases


@pytest.mark.slow
def test_a_replan_hands_relay_2_to_the_new_holder(full_mission):
    out, parts = full_mission
    relay2 = parts["relay2"]
    assert relay2["relay"] == "quads-3" and relay2["role_taking"]["revision"] == 1
    old = relay2["role_taking"]["handed_over"]
    assert [h["vehicle"] for h in old] == ["quads-1"] and old[0]["to_s"] == pytest.approx(REPLAN_S + 0.01)
    assert old[0]["summary"]["relay"] == "quads-1"
    # the new holder flies from the hand-over on; its files beside the first holder's
    assert parts["quads"]["vehicles"]["quads-3"]["max_altitude_m"] > 0.5
    assert (out / "relay2.csv").exists() and (out / "relay2-revision-1" / "relay2.csv").exists()
    # the others kept their vehicles: the revision moved only relay-2
    assert parts["relay1"]["role_taking"]["handed_over"] == []


@pytest.mark.slow
def test_the_timeline_reports_decisions_phases_and_the_end_to_end_figures(full_mission):
    out, parts = full_mission
    t = parts["timeline"]
    decisions = [e for e in t["timeline"] if e["what"] != "phase"]
    assert [(d["what"], d["revision"]) for d in decisions] == [("coalition", 0), ("re-plan", 1)]
    assert decisions[1]["lost"] == {"quads-1": "silent for 1 s"} and decisions[1]["roles"]["relay-2"] == "quads-3"
    assert t["replans"] == 1
    assert set(t["phases"]) == {"lift", "relay1", "relay2"}
    assert t["phases"]["relay2"]["starts"] == 2  # the first holder and the new one
    assert t["collisions"] == 0 and t["closest_approach_m"] > t["collision_distance_m"]
    assert t["deployed_from_s"] is None and t["c_min_deployed"] is None  # the window opens with the sensing
    # 6 s in, no phase is done: the run reports what is still open
    assert t["outcome"] == "incomplete" and "lift" in t["reason"] and t["bytes_delivered"] == 0
    assert t["delivered"] is False
    data = (out / "timeline_map.png").read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 50_000


@pytest.mark.slow
def test_the_fleet_without_heavy_hooks_the_rover_on_the_planners_other_lifter(tmp_path):
    # the planner's roles, the real lift: quads-0 flies to the rover and its hook catches it (~8.1 s)
    outcome = LocalBus(apply_overrides(load("full-mission-no-heavy"), ["duration_s=8.5"]), tmp_path).run()
    assert outcome.error is None, outcome.error
    parts = json.loads((tmp_path / "summary.json").read_text())["participants"]
    assert parts["lift"]["role_taking"]["vehicle"] == "quads-0"
    quads = parts["quads"]["vehicles"]
    assert quads["quads-0"]["hooked_body"] == "rover" and 7.5 < quads["quads-0"]["load_grabbed_s"] < 8.5
    assert all(quads[q]["hooked_body"] is None for q in ("quads-1", "quads-2", "quads-3"))
    assert parts["rover"]["vehicles"]["rover"]["carried_by"] == "quads-0"
    assert parts["timeline"]["phases"]["lift"]["event"] == "started" and parts["timeline"]["collisions"] == 0


@pytest.mark.slow
def test_a_failed_lift_fails_every_phase_waiting_after_it_with_the_reason(tmp_path):
    # the no-heavy fleet, whose hooks may catch only the spare: quads-0's grabs above the rover are
    # refused, and the relay, the sensing, the store and the mule that wait for the placement fail too
    scenario = apply_overrides(load("full-mission-no-heavy"), ["duration_s=10.5", 'quads.hook.carryable=["spare"]'])
    outcome = LocalBus(scenario, tmp_path).run()
    assert outcome.error is None, outcome.error
    parts = json.loads((tmp_path / "summary.json").read_text())["participants"]
    phases = parts["timeline"]["phases"]
    lift = phases["lift"]["detail"]["reason"]
    assert phases["lift"]["event"] == "failed" and lift.startswith("the gripper grab was refused 3 times")
    assert "spare" in lift and parts["lift"]["role_taking"]["vehicle"] == "quads-0"
    after = {name: (phases[name]["event"], phases[name]["detail"]["reason"])
             for name in ("relay2", "sensing", "sensor_data", "mule")}
    assert after == {"relay2": ("failed", f"lift failed: {lift}"), "sensing": ("failed", f"lift failed: {lift}"),
                     "sensor_data": ("failed", f"lift failed: {lift}"),
                     "mule": ("failed", f"sensor_data failed: lift failed: {lift}")}
    assert phases["mule"]["ended_s"] - phases["lift"]["ended_s"] <= 0.05  # within a few bus steps
    assert parts["timeline"]["outcome"] == "failed" and parts["timeline"]["reason"] == f"lift: {lift}"
    # the mule's vehicle never left the ground, and its summary says why
    assert parts["quads"]["vehicles"]["quads-3"]["armed_time_s"] == 0
    assert parts["mule"]["failure_reason"] == f"never took off: sensor_data failed: lift failed: {lift}"


def _timeline_summary(tmp_path, steps):
    """The timeline's summary after ``steps``: one list of (key, payload) per bus step."""
    from bridge.participant import StepInfo, in_process
    from bridge.schemas.clock import Message
    from mission.team import timeline

    mounted = in_process(timeline, "timeline", {"plots": False}, tmp_path)
    for k, messages in enumerate(steps):
        mounted.step(StepInfo(k, k * 10_000, 10_000), [Message("p", i, key, payload)
                                                       for i, (key, payload) in enumerate(messages)])
    return mounted.finish(StepInfo(len(steps), len(steps) * 10_000, 10_000), [])


def test_the_timeline_reports_a_delivery_with_the_phases_own_figures(tmp_path):
    from bridge.schemas.team import ROLES_KEY, PhaseEvent, Role, RoleAssignment, phase_key

    roles = RoleAssignment(0, 0.0, "t", ("q0", "q1", "r0"), {}, ("q0", "q1", "r0"), True, "initial plan",
                           (Role("lifter", "lift", "q0"), Role("mule", "mule", "q1"), Role("sensor", "sensor", "r0")))
    lift_done = PhaseEvent("lift", "done", 0.02, {"placed_body": "r0", "error_m": 0.04})
    mule_done = PhaseEvent("mule", "done", 0.03, {"bytes_uploaded": 5_000_000, "bytes_delivered": 5_000_000,
                                                  "t_delivered_s": 0.03})
    t = _timeline_summary(tmp_path, [
        [(ROLES_KEY, roles.encode())],
        [(phase_key("lift"), PhaseEvent("lift", "started", 0.01).encode())],
        [(phase_key("lift"), lift_done.encode()),
         (phase_key("sensing"), PhaseEvent("sensor", "started", 0.02).encode())],
        [(phase_key("mule"), mule_done.encode())]])
    assert (t["outcome"], t["delivered"], t["bytes_delivered"], t["t_delivered_s"]) == (
        "delivered", True, 5_000_000, 0.03)
    assert t["placement_error_m"] == 0.04 and t["deployed_from_s"] == 0.02
    assert t["phases"]["lift"] | {"detail": None} == {"phase": "lift", "started_s": 0.01, "ended_s": 0.02,
                                                      "event": "done", "duration_s": 0.01, "starts": 1,
                                                      "detail": None}
    assert [e["what"] for e in t["timeline"]] == ["coalition", "phase", "phase", "phase", "phase"]
    # an integrated run's mule was counted lost after it delivered (it landed before it said
    # done), and no coalition was left: the data at the base is still the outcome
    none_left = RoleAssignment(1, 0.04, "t", ("q0", "q1", "r0"), {"q1": "disarmed"}, (), False, "no flight left")
    later = _timeline_summary(tmp_path / "later", [
        [(ROLES_KEY, roles.encode())], [(phase_key("mule"), mule_done.encode())], [(ROLES_KEY, none_left.encode())]])
    assert later["outcome"] == "delivered" and later["reason"] == (
        "5000000 bytes at the base; then revision 1: no flight left")


def test_the_timeline_reports_why_no_coalition_can_or_which_phase_failed(tmp_path):
    from bridge.schemas.team import ROLES_KEY, PhaseEvent, Role, RoleAssignment, phase_key

    first = RoleAssignment(0, 0.0, "t", ("q0", "q1"), {}, ("q0",), True, "initial plan",
                           (Role("relay-1", "relay", "q0"),))
    none_left = RoleAssignment(1, 0.01, "t", ("q0", "q1"), {"q0": "battery failsafe"}, (), False,
                               "q0 lost: no vehicle left has the radio range relay-1 needs")
    t = _timeline_summary(tmp_path / "a", [[(ROLES_KEY, first.encode())], [(ROLES_KEY, none_left.encode())]])
    assert (t["outcome"], t["replans"]) == ("infeasible", 1) and "no vehicle left" in t["reason"]
    failed = PhaseEvent("lift", "failed", 0.01, {"reason": "the load never left the ground"})
    (tmp_path / "b").mkdir()
    t = _timeline_summary(tmp_path / "b", [[(ROLES_KEY, first.encode())], [(phase_key("lift"), failed.encode())]])
    assert t["outcome"] == "failed" and t["reason"] == "lift: the load never left the ground"


def test_the_run_line_says_the_missions_outcome():
    from bridge.run_result import run_result

    entry = {"outcome": "delivered", "reason": "5000000 bytes at the base", "bytes_delivered": 5_000_000,
             "t_delivered_s": 52.3, "replans": 1, "collisions": 0}
    said = run_result({"completed": True, "participants": {"timeline": entry}})
    assert said == "mission delivered 5 MB at the base at 52.3 s, 1 re-plan, 0 collisions"
    entry = {**entry, "outcome": "infeasible", "reason": "no vehicle left can lift", "replans": 2}
    assert run_result({"completed": True, "participants": {"timeline": entry}}) == (
        "mission infeasible (no vehicle left can lift), 2 re-plans, 0 collisions")
