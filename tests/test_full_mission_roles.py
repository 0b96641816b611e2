"""Participants take their role from the planner's RoleAssignment at run time: the template
language, the mount on the role's vehicle, the hand-over at a re-plan, the stop."""

from __future__ import annotations

import json

import pytest

from bridge.participant import StepInfo, in_process
from bridge.params import ParamError
from bridge.scenario import load
from bridge.schemas.clock import Message
from bridge.schemas.team import ROLES_KEY, PhaseEvent, Role, RoleAssignment, phase_key
from mission.team import role_taker
from mission.team.fleet import vehicle_facts
from mission.team.templates import Filler, TemplateError, check_templates

FLEET = """
seed = 0
step_s = 0.01
duration_s = 0.1
[[participants]]
name = "quads"
module = "vehicles.quadrotor_participant"
params = { count = 3, system_id = 4, physics = { max_thrust_n = 4.5 } }
[[participants]]
name = "rovers"
module = "vehicles.rover_participant"
params = { count = 2, system_id = 21 }
[[participants]]
name = "base"
module = "vehicles.fixed_participant"
params = { kind = "base_station" }
"""
IDS = {"quads-0": 4, "quads-1": 5, "quads-2": 6, "rovers-0": 21, "rovers-1": 22}
FACTS = {body: {"system_id": n, **({"max_total_thrust_n": 18.0} if body.startswith("quads") else {})}
         for body, n in IDS.items()}
ROLES = (Role("lifter", "lift", "quads-2", {"drop_xy": [1.5, -0.5], "hook": {"depth_m": 0.2}}),
         Role("relay-1", "relay", "quads-0"), Role("relay-2", "relay", "quads-1"),
         Role("sensor", "sensor", "rovers-1"))
FLEET_NAMES = tuple(IDS) + ("base",)


def _assignment(revision=0, roles=ROLES, feasible=True, reason="initial plan", lost=None):
    members = tuple(dict.fromkeys(r.vehicle for r in roles))
    return RoleAssignment(revision, revision * 5.0, "full mission", FLEET_NAMES, lost or {}, members, feasible,
                          reason, roles)


def test_vehicle_facts_count_system_ids_up_and_take_the_physics_overrides(tmp_path):
    (tmp_path / "fleet.toml").write_text(FLEET)
    # 4 x 4.5 N (the Hummingbird's 4 x 3.6 N overridden); the fixed node has no MAVLink
    assert vehicle_facts(load(str(tmp_path / "fleet.toml"))) == FACTS


def test_templates_give_vehicles_ids_and_role_parameters_with_their_types():
    fill = Filler(_assignment(), "lifter", FACTS).fill
    assert fill({"quad": "{role}", "id": "{role.system_id}", "thrust": "{role.max_total_thrust_n}",
                 "load": "{sensor}", "drop": "{role.params.drop_xy}",
                 "depth": "{lifter.params.hook.depth_m}", "relays": "{kind:relay}",
                 "relay_ids": "{kind:relay.system_id}", "nested": [{"r": "{relay-2.vehicle}"}],
                 "drop_xy": ["{role.params.drop_xy.0}", "{role.params.drop_xy.1}"],
                 "text": "at {role}", "n": 3}) == {
        "quad": "quads-2", "id": 6, "thrust": 18.0, "load": "rovers-1", "drop": [1.5, -0.5], "depth": 0.2,
        "relays": ["quads-0", "quads-1"], "relay_ids": [4, 5], "nested": [{"r": "quads-1"}],
        "drop_xy": [1.5, -0.5], "text": "at {role}", "n": 3}
    assert fill("{kind:mule}") == []  # no role of that kind in this revision


@pytest.mark.parametrize(("text", "why"), [
    ("{relay-9}", "has no role 'relay-9'"),
    ("{role.params.speed}", "has no parameter 'speed'"),
    ("{role.params.hook.width}", "has no parameter 'hook.width'"),
    ("{sensor.max_total_thrust_n}", "'rovers-1' has no 4 f_max"),
    ("{role.params.drop_xy.2}", "'drop_xy.2': the list has 2 items"),
])
def test_templates_name_what_the_revision_lacks(text, why):
    with pytest.raises(TemplateError, match=why):
        Filler(_assignment(), "lifter", FACTS).fill(text)


@pytest.mark.parametrize("text", ["{role.mass}", "{kind:relay.params.x}", "{role sensor}", "{role.params}"])
def test_malformed_templates_are_refused_before_any_role_arrives(text):
    with pytest.raises(TemplateError):
        check_templates({"a": [text]})


def _taker(tmp_path, role="relay-2", start_after=None, **params):
    (tmp_path / "scenario.toml").write_text(FLEET)  # what both buses write before step 0
    raw = {"module": "team_probe", "role": role, "params": {
        "vehicle": "{role}", "system_id": "{role.system_id}", "team": "{kind:relay}", **params}}
    if start_after:
        raw["start_after"] = start_after
    return in_process(role_taker, "relay2", raw, tmp_path)


def _message(sender, key, payload, seq=0):
    return Message(sender, seq, key, payload)


def _step(mounted, step, *messages):
    info = StepInfo(step, step * 10_000, 10_000)
    mounted.step(info, list(messages))
    _, _, raw = mounted.context.take_outbox()
    return [(key, PhaseEvent.decode(payload)) for _, key, payload in raw if key == phase_key("relay2")]


def _roles(assignment):
    return _message("planner", ROLES_KEY, assignment.encode())


def test_the_taker_mounts_the_module_on_its_roles_vehicle_with_its_system_id(tmp_path):
    mounted = _taker(tmp_path)
    assert _step(mounted, 0) == []  # no roles yet: nothing is built
    assert not (tmp_path / "relay2.txt").exists()
    events = _step(mounted, 1, _roles(_assignment()))
    assert [e.event for _, e in events] == ["started"] and events[0][1].phase == "relay"
    assert events[0][1].detail == {"role": "relay-2", "vehicle": "quads-1", "revision": 0}
    _step(mounted, 2)
    summary = mounted.finish(StepInfo(3, 30_000, 10_000), [])
    assert summary["vehicle"] == "quads-1" and summary["system_id"] == 5 and summary["steps"] == 2
    assert summary["team"] == ["quads-0", "quads-1"]
    assert summary["role_taking"]["state"] == "running" and summary["role_taking"]["revision"] == 0
    assert (tmp_path / "relay2.txt").read_text() == "quads-1"


def test_a_module_with_its_own_phase_events_publishes_them_alone(tmp_path):
    mounted = _taker(tmp_path, phase_events=True)
    events = _step(mounted, 0, _roles(_assignment()))
    assert [(e.phase, e.event) for _, e in events] == [("probe", "started")]  # the module's, not the wrapper's


def test_a_phase_that_reported_done_keeps_its_vehicle_through_a_replan(tmp_path):
    # the data mule of an integrated run published done the step the planner saw it disarm
    # after landing: the re-plan that followed must not send another vehicle to fly it again
    mounted = _taker(tmp_path, phase_events=True, done_at_step=1)
    _step(mounted, 0, _roles(_assignment()))
    assert [e.event for _, e in _step(mounted, 1)] == ["done"]
    replan = _assignment(1, (ROLES[1], Role("relay-2", "relay", "quads-2"), ROLES[3]), reason="quads-1 lost")
    assert _step(mounted, 2, _roles(replan)) == []
    assert _step(mounted, 3, _roles(_assignment(2, (), feasible=False, reason="none left"))) == []
    summary = mounted.finish(StepInfo(4, 40_000, 10_000), [])
    assert summary["vehicle"] == "quads-1" and summary["steps"] == 4
    taking = summary["role_taking"]
    assert taking["state"] == "done" and taking["handed_over"] == []
    assert [d["decision"] for d in taking["decisions"]].count("keep") == 2
    assert not (tmp_path / "relay2-revision-1").exists()


def test_a_replan_hands_the_role_to_the_new_holder_and_keeps_the_old_ones_files(tmp_path):
    mounted = _taker(tmp_path)
    _step(mounted, 0, _roles(_assignment()))
    _step(mounted, 1)
    # quads-1 lost: relay-2 moves to quads-2 (the lifter's role is dropped in this revision)
    replan = _assignment(1, (ROLES[1], Role("relay-2", "relay", "quads-2"), ROLES[3]),
                         reason="quads-1 lost: battery failsafe", lost={"quads-1": "battery failsafe"})
    events = _step(mounted, 2, _roles(replan))
    assert [e.detail["vehicle"] for _, e in events] == ["quads-2"]
    # a revision that keeps the vehicle keeps the running participant
    assert _step(mounted, 3, _roles(_assignment(2, replan.roles, reason="same team"))) == []
    summary = mounted.finish(StepInfo(4, 40_000, 10_000), [])
    assert summary["vehicle"] == "quads-2" and summary["system_id"] == 6 and summary["steps"] == 2
    old = summary["role_taking"]["handed_over"]
    assert len(old) == 1 and old[0]["vehicle"] == "quads-1" and old[0]["summary"]["steps"] == 2
    assert "quads-1 lost" in old[0]["why"] and old[0]["to_s"] == pytest.approx(0.02)
    assert (tmp_path / "relay2.txt").read_text() == "quads-1"
    assert (tmp_path / "relay2-revision-1" / "relay2.txt").read_text() == "quads-2"
    json.dumps(summary)  # summary.json takes it as it is


def test_of_two_revisions_in_one_step_the_later_one_counts(tmp_path):
    mounted = _taker(tmp_path)
    replan = _assignment(1, (ROLES[1], Role("relay-2", "relay", "quads-2"), ROLES[3]), reason="quads-1 lost")
    events = _step(mounted, 0, _roles(replan), _roles(_assignment()))
    assert [e.detail["vehicle"] for _, e in events] == ["quads-2"]


def test_an_infeasible_revision_stops_the_participant_and_says_why(tmp_path):
    mounted = _taker(tmp_path)
    _step(mounted, 0, _roles(_assignment()))
    events = _step(mounted, 1, _roles(_assignment(1, (), feasible=False, reason="no vehicle left can relay")))
    assert [e.event for _, e in events] == ["failed"]
    assert "no vehicle left can relay" in events[0][1].detail["reason"]
    taking = mounted.finish(StepInfo(2, 20_000, 10_000), [])["role_taking"]
    assert taking["vehicle"] is None and "no coalition can do the task" in taking["state"]
    assert taking["handed_over"][0]["vehicle"] == "quads-1"


def test_start_after_waits_for_the_phase_event_and_follows_its_failure(tmp_path):
    lift_done = PhaseEvent("lift", "done", 1.0, {"placed_xy": [1.5, -0.5]})
    (tmp_path / "a").mkdir()
    mounted = _taker(tmp_path / "a", start_after={"participant": "lift", "event": "done", "phase": "lift"})
    _step(mounted, 0, _roles(_assignment()))
    _step(mounted, 1, _message("lift", phase_key("lift"), PhaseEvent("lift", "started", 0.5).encode()),
          _message("lift", phase_key("lift"), PhaseEvent("hook", "done", 0.5).encode()))  # not its phase
    assert not (tmp_path / "a" / "relay2.txt").exists()
    assert [e.event for _, e in _step(mounted, 2, _message("lift", phase_key("lift"), lift_done.encode()))] == [
        "started"]
    assert (tmp_path / "a" / "relay2.txt").read_text() == "quads-1"

    (tmp_path / "b").mkdir()
    waiting = _taker(tmp_path / "b", start_after={"participant": "lift", "event": "done"})
    _step(waiting, 0, _roles(_assignment()))
    failed = PhaseEvent("lift", "failed", 2.0, {"reason": "load never left the ground"})
    events = _step(waiting, 1, _message("lift", phase_key("lift"), failed.encode()))
    assert [e.event for _, e in events] == ["failed"]
    assert events[0][1].detail["reason"] == "lift failed: load never left the ground"
    _step(waiting, 2, _message("lift", phase_key("lift"), lift_done.encode()))  # too late: it stopped
    assert not (tmp_path / "b" / "relay2.txt").exists()


def test_the_wrapped_modules_parameter_names_are_checked_before_step_0(tmp_path):
    with pytest.raises(ParamError, match="no parameter 'vehicel'.*vehicle"):
        in_process(role_taker, "t", {"module": "team_probe", "role": "sensor", "params": {"vehicel": "{role}"}},
                   tmp_path)
    with pytest.raises(ParamError, match="not a template"):
        in_process(role_taker, "t", {"module": "team_probe", "role": "sensor", "params": {"vehicle": "{role!}"}},
                   tmp_path)


def test_the_roles_and_phase_events_are_json_channels_of_the_recording():
    from bridge.foxglove_channels import FoxgloveView
    from foxglove_helpers import decode

    event = PhaseEvent("lift", "done", 12.5, {"placed_xy": [1.5, -0.5], "error_m": 0.04})
    messages = FoxgloveView(0).messages(10_000, [_roles(_assignment()),
                                                 _message("lift", phase_key("lift"), event.encode())])
    decoded = {m.channel.topic: decode(m.channel.schema_name, m.channel.schema_encoding, m.channel.schema_data,
                                       m.channel.message_encoding, m.data) for m in messages}
    roles = decoded[f"/bus/{ROLES_KEY}"]  # validated against its JSON Schema
    assert roles["roles"][0] == {"name": "lifter", "kind": "lift", "vehicle": "quads-2",
                                 "params": {"drop_xy": [1.5, -0.5], "hook": {"depth_m": 0.2}}}
    assert decoded[f"/bus/{phase_key('lift')}"] == {"phase": "lift", "event": "done", "t_s": 12.5,
                                                    "detail": {"placed_xy": [1.5, -0.5], "error_m": 0.04}}
