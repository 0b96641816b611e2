"""The coalition planner on the bus: schema, gate, staffing, and coalition-relays end to end."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import shared_run

from bridge.inbox import Inbox, Received
from bridge.local_bus import LocalBus
from bridge.scenario import ScenarioError, apply_overrides, check_parameters, load
from bridge.schemas.clock import SchemaError
from bridge.schemas.coalition import COALITION_KEY, CoalitionAssignment
from mission.coalition.membership import CoalitionGate, Membership
from mission.coalition.staffed import staff

CHOSEN = {"relays-0", "relays-2", "relays-3", "sensors-0", "sensors-1", "sensors-3", "sensors-4"}
LEFT_OUT = {"relays-1", "relays-4", "sensors-2", "sensors-5"}
MESSAGE = CoalitionAssignment("t", ("a", "b", "c"), ("a", "c"), True, 0.5, 1.25)


def test_coalition_message_round_trips_and_refuses_others():
    assert CoalitionAssignment.decode(MESSAGE.encode()) == MESSAGE
    with pytest.raises(SchemaError):
        CoalitionAssignment.decode(b"\x01\x02")
    with pytest.raises(SchemaError):
        CoalitionAssignment.decode(MESSAGE.encode().replace(b'"version":1', b'"version":9'))
    with pytest.raises(SchemaError):
        CoalitionAssignment.decode(CoalitionAssignment("t", ("a",), ("z",)).encode())


def _inbox(message):
    return Inbox([Received("planner", 0, COALITION_KEY, message.encode(), message, COALITION_KEY)])


def test_gate_answers_undecided_in_out():
    inside, outside, anyone = CoalitionGate(("a",)), CoalitionGate(("a", "b")), CoalitionGate(())
    assert inside.update(Inbox([])) is Membership.UNDECIDED
    assert inside.update(_inbox(MESSAGE)) is Membership.IN
    assert outside.update(_inbox(MESSAGE)) is Membership.OUT
    assert anyone.update(_inbox(MESSAGE)) is Membership.IN
    assert inside.left_out() == {"b"}
    # the first message decides
    assert inside.update(_inbox(CoalitionAssignment("t", ("a",), ()))) is Membership.IN
    infeasible = CoalitionGate(())
    assert infeasible.update(_inbox(CoalitionAssignment("t", ("a",), (), feasible=False))) is Membership.OUT


def test_staffing_drops_left_out_names_from_lists_and_tables_only():
    raw = {"team": ["s0", "s1", "s2"], "relay": "s1", "vicinity": {"s1": 1.0, "base": 2.0}, "eta": [0.1, 0.2],
           "empty": []}
    assert staff(raw, frozenset({"s1"})) == {"team": ["s0", "s2"], "relay": "s1", "vicinity": {"base": 2.0},
                                             "eta": [0.1, 0.2], "empty": []}


def test_planner_refuses_an_infeasible_task_or_a_bad_fleet_before_step_0():
    scenario = load("coalition-relays")
    with pytest.raises(ScenarioError, match="infeasible task: no coalition can cover resource 'radio'"):
        check_parameters(apply_overrides(scenario, ["planner.requires.radio=50"]))
    with pytest.raises(ScenarioError, match=r"breaks \(5.9\)"):
        check_parameters(apply_overrides(scenario, ["planner.agents.relays-0.radio=9"]))
    with pytest.raises(ScenarioError, match="no body 'relays-9'"):
        check_parameters(apply_overrides(scenario, ["planner.agents.relays-9={radio = 1}"]))
    with pytest.raises(ScenarioError, match="sensorz"):  # the wrapped module's own parameters are checked
        check_parameters(apply_overrides(scenario, ["sensor0.params.sensor=sensorz"]))


# two agents with the same vector (alpha, zulu), declared out of name order: Algorithm 5.2
# needs one of them, and which one follows the order the planner sees the agents in
TIED_FLEET = """
seed = 0
step_s = 0.01
duration_s = 0.05
[[participants]]
name = "zulu"
module = "vehicles.fixed_participant"
params = { position = [0.0, 0.0, 0.0] }
[[participants]]
name = "alpha"
module = "vehicles.fixed_participant"
params = { position = [1.0, 0.0, 0.0] }
[[participants]]
name = "mike"
module = "vehicles.fixed_participant"
params = { position = [2.0, 0.0, 0.0] }
[[participants]]
name = "planner"
module = "mission.coalition.planner"
[participants.params]
requires = { sensing = 2, radio = 2 }
plots = false
[participants.params.agents]
zulu = { sensing = 2 }
alpha = { sensing = 2 }
mike = { radio = 2 }
"""


@pytest.mark.slow
def test_the_planner_picks_the_same_team_on_both_buses_when_agents_tie(tmp_path):
    # the multi-process bus hands the planner its tables with sorted keys, the in-process
    # bus in the scenario's order; before the planner sorted by name, zulu was chosen in
    # process and alpha on the bus
    scenario = tmp_path / "tied.toml"
    scenario.write_text(TIED_FLEET)
    members = {}
    for bus, extra in (("bus", ()), ("local", ("--in-process",))):
        out, _ = shared_run(tmp_path / bus, str(scenario), *extra, timeout=120.0)
        planner = json.loads((out / "summary.json").read_text())["participants"]["planner"]
        members[bus] = planner["members"]
    assert members["bus"] == members["local"] == ["mike", "alpha"]


def _csv_column(path, name):
    with open(path) as handle:
        return [float(row[name]) for row in csv.DictReader(handle)]


@pytest.fixture(scope="module")
def staffed_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("coalition-relays")
    # 10 s: takeoff 0-4 s, deployment 4-8 s, the sensors move from 8 s
    scenario = apply_overrides(load("coalition-relays"), ["duration_s=10.0"])
    outcome = LocalBus(scenario, out).run()
    assert outcome.error is None, outcome.error
    return out, outcome.summary["participants"]


@pytest.mark.slow
def test_the_planner_chooses_three_relays_and_four_sensors(staffed_run):
    _, parts = staffed_run
    planner = parts["planner"]
    assert set(planner["members"]) == CHOSEN and set(planner["left_out"]) == LEFT_OUT
    assert planner["capability_vector"] == {"sensing": 8.0, "radio": 7.0}
    assert planner["gap_agents"] == 0 and planner["optimum_proven"]
    for name in ("sensor2", "sensor5", "r1_learn", "r4_learn"):
        assert parts[name]["coalition_membership"] == "out"
    for name in ("sensor0", "sensor1", "sensor3", "sensor4", "r0_learn", "r2_learn", "r3_learn", "channel", "team"):
        assert parts[name]["coalition_membership"] == "in"


@pytest.mark.slow
def test_the_chosen_team_flies_the_relays_mission(staffed_run):
    out, parts = staffed_run
    quads, rovers = parts["relays"]["vehicles"], parts["sensors"]["vehicles"]
    for relay in ("relays-0", "relays-2", "relays-3"):
        assert quads[relay]["max_altitude_m"] > 0.9 and quads[relay]["armed_time_s"] > 9.0
    for sensor in ("sensors-0", "sensors-1", "sensors-3", "sensors-4"):
        assert rovers[sensor]["distance_m"] > 0.1
        assert max(_csv_column(out / f"{sensor}.csv", "armed")) == 1
    # the team's figures are over the chosen ones only, and every team link is up
    assert parts["team"]["sensors_connected_min"] == 4
    assert parts["r0_learn"]["q_exchange"]["received"] > 0


@pytest.mark.slow
def test_the_others_never_arm_and_stay_on_the_ground(staffed_run):
    out, parts = staffed_run
    quads, rovers = parts["relays"]["vehicles"], parts["sensors"]["vehicles"]
    for relay in ("relays-1", "relays-4"):
        assert quads[relay]["armed_time_s"] == 0 and quads[relay]["max_altitude_m"] == 0
        assert max(_csv_column(out / f"{relay}.csv", "armed")) == 0
    for sensor in ("sensors-2", "sensors-5"):
        assert rovers[sensor]["distance_m"] == 0
        assert max(_csv_column(out / f"{sensor}.csv", "armed")) == 0
    # their mission participants were never built: no learner output for the left-out relays
    assert not (out / "r1_learn.csv").exists() and not (out / "r4_learn.csv").exists()
    assert (out / "r0_learn.csv").exists()
    # and the channel carries only the team's radios
    ends = {link[k] for link in parts["channel"]["links"] for k in ("src", "dst")}
    assert ends and not ends & LEFT_OUT


@pytest.mark.slow
def test_the_run_draws_the_coalition_and_the_team(staffed_run):
    out, _ = staffed_run
    for name in ("planner_coalition.png", "team_connectivity.png"):  # the planner's; the team monitor's
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20_000, name


@pytest.mark.slow
def test_the_staffed_mission_gives_the_same_bytes_on_both_buses(coalition_relays_short_runs):
    import json

    # `skyground run coalition-relays --duration 3` on each bus, each checked to leave no
    # process behind; the bus run is test_bundled_scenarios.py's smoke run too (conftest.py)
    outs = coalition_relays_short_runs

    def files(out):
        return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
                if p.is_file() and p.parts[len(out.parts)] != "logs" and p.name != "summary.json"}

    a, b = files(outs["bus"]), files(outs["local"])
    assert sorted(a) == sorted(b) and "relays-0.csv" in a and "r0_learn.csv" in a
    assert [f for f in a if a[f] != b[f]] == []
    parts = [json.loads((outs[k] / "summary.json").read_text())["participants"] for k in ("bus", "local")]
    assert parts[0] == parts[1]
    assert parts[0]["r1_learn"]["coalition_membership"] == "out"
