"""Capabilities derived from the models, the full mission's roles, and the re-plan on a loss."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bridge.local_bus import LocalBus
from bridge.scenario import ScenarioError, apply_overrides, check_parameters, parse_scenario
from channel.params import load_rf
from channel.rf import rss_db
from mission.coalition.capabilities import bodies, capabilities, median_range_m, tables_of
from mission.coalition.roles import form_team, replan, task_from_table

# A bundled-style fleet (docs/coalition.md, "Roles"): a heavy lifter (stronger rotors), a plain
# Hummingbird, two relays carrying 189 g of radio gear (too heavy to lift a rover at <= 50 %
# hover thrust), a quadrotor with an optical transceiver and two rovers; the base and the channel.
EXAMPLE = Path(__file__).parents[1] / "mission" / "coalition" / "examples" / "roles_fleet.toml"
FLEET = EXAMPLE.read_text()
# the lifter's mission: offboard setpoints until 1 s, then its setpoint-loss failsafe
# (COM_OF_LOSS_T = 1 s; COM_OBL_RC_ACT = 4: Land, set by the test) turns its HEARTBEAT CRITICAL
FAILING = """
[[participants]]
name = "fly"
module = "mission.takeoff_hold"
params = { system_id = 2, method = "offboard", arm_at_s = 0.1, thrust = 0.45, stream_until_s = 1.0 }
"""


def _scenario(text, tmp_path, name="fleet.toml"):
    path = tmp_path / name
    path.write_text(text)
    import tomllib
    return parse_scenario(tomllib.loads(text), str(path), path.stem)


def _without(text: str, participant: str) -> str:
    """FLEET without the participant ``participant`` and its channel node."""
    blocks = text.split("[[participants]]")
    kept = [b for b in blocks if f'name = "{participant}"\n' not in b]
    return "[[participants]]".join(kept).replace(f'"{participant}", ', "")


def _team(scenario, method="heuristic"):
    tables = {n: t for n, t in tables_of(scenario).items() if n != "planner"}
    vectors, found = capabilities(tables), bodies(tables)
    planner = next(p for p in scenario.participants if p.name == "planner")
    task = task_from_table("full mission", planner.params["roles"], found, vectors)
    fleet = sorted(n for n, b in found.items() if b.kind != "fixed")
    return task, vectors, found, form_team(task, vectors, found, fleet, method)


def test_lift_comes_from_the_thrust_margin_heavier_bodies_lift_less(tmp_path):
    vectors = capabilities(tables_of(_scenario(FLEET, tmp_path)))
    # 4 f_max 0.5 / g - m_q: 4 * 3.6 * 0.5 / 9.81 - 0.531 (the Hummingbird's stated 200 g)
    assert vectors["lifter"]["lift"].amount == pytest.approx(4 * 3.6 * 0.5 / 9.81 - 0.531)
    assert vectors["lifter"]["lift"].amount == pytest.approx(0.2, abs=0.005)
    assert vectors["heavy"]["lift"].amount > vectors["lifter"]["lift"].amount > vectors["relays-0"]["lift"].amount
    assert "participant 'heavy' physics.max_thrust_n" in vectors["heavy"]["lift"].source
    assert "participant 'relays' physics.mass_kg" in vectors["relays-0"]["flight"].source
    # rovers: the rover model's speed and sensor range; fixed nodes: only a radio
    assert vectors["rovers-0"]["ground"].amount == 0.5 and vectors["rovers-0"]["sensing"].amount == 0.5
    assert set(vectors["base"]) == {"radio"}
    assert set(vectors["mule"]) == {"flight", "lift", "radio", "optical"}
    assert "optical" not in vectors["heavy"]


def test_radio_range_is_where_the_median_rss_meets_the_threshold(tmp_path):
    rf = load_rf("rf_table_3_1")
    vectors = capabilities(tables_of(_scenario(FLEET, tmp_path)))
    quad, omni = vectors["relays-0"]["radio"].amount, vectors["base"]["radio"].amount
    assert quad > omni  # four arm antennas at their peak gain against one omni
    assert float(rss_db(np.array(omni), rf)) == pytest.approx(rf.rss_threshold_db, abs=1e-9)
    assert float(rss_db(np.array(quad), rf, g_tx_db=12.15)) == pytest.approx(rf.rss_threshold_db, abs=0.01)
    # inside the close-in distance the free-space slope applies
    assert median_range_m(rf, -50.0, 0.0) < rf.reference_distance_m
    assert float(rss_db(np.array(median_range_m(rf, -50.0, 0.0)), rf, g_tx_db=-50.0)) == pytest.approx(
        rf.rss_threshold_db, abs=1e-9)
    assert median_range_m(rf, -60.0, 0.0) == 0.0  # below v even at zero path loss


def test_the_best_lifter_lifts_and_without_it_the_other_does(tmp_path):
    _, _, _, team = _team(_scenario(FLEET, tmp_path))
    first = team.assignment
    assert first.feasible and first.role_of("heavy").name == "lifter"
    assert {r.name for r in first.roles} == {"lifter", "relay-1", "mule", "sensor"}
    assert first.role_of("mule").kind == "mule" and first.of_kind("sensor")[0].vehicle.startswith("rovers-")
    lifter = first.of_kind("lift")[0]
    assert lifter.params["pickup"] == first.of_kind("sensor")[0].vehicle and lifter.params["drop"] == [1.0, 1.0, 0.0]
    assert first.of_kind("relay")[0].params == {"index": 1}
    assert len(set(first.members)) == len(first.roles)
    _, _, _, other = _team(_scenario(_without(FLEET, "heavy"), tmp_path, "no-heavy.toml"))
    assert other.assignment.feasible and other.assignment.role_of("lifter").name == "lifter"
    assert other.assignment.members != first.members


def test_the_mule_needs_the_radio_range_to_the_base_and_a_row_counts_one_roles_worth():
    from mission.coalition.capabilities import Capability
    from mission.coalition.roles import DEFAULT_MULE_RANGE_M, problem

    def quad(radio_m):
        return {"flight": Capability(2.5, "thrust/weight", "t"), "radio": Capability(radio_m, "m", "t"),
                "optical": Capability(1.0, "transceiver", "t")}

    vectors = {"far": quad(13.6), "near": quad(2.0), "deaf": quad(1.0)}
    task = task_from_table("t", {"relay": {"count": 1, "range_m": 5.0}, "mule": {"base": "base"}}, {}, vectors)
    mule = task.roles[1]
    # the base from the delivery point, 0.5 m beside and 1.0 m above it
    assert mule.needs["radio"].amount == pytest.approx(1.1180, abs=1e-4) == DEFAULT_MULE_RANGE_M
    assert mule.params == {"base": "base"}
    p = problem(task, vectors, ["far", "near", "deaf"])
    radio = p.resources.index("radio")
    # far covers a relay's 5 m, near only the mule's 1.12 m, deaf neither
    assert list(p.capabilities[:, radio]) == pytest.approx([5.0, DEFAULT_MULE_RANGE_M, 0.0])
    assert p.requirement[radio] == pytest.approx(5.0 + DEFAULT_MULE_RANGE_M)
    team = form_team(task, vectors, {}, ["far", "near", "deaf"]).assignment
    assert {r.name: r.vehicle for r in team.roles} == {"relay-1": "far", "mule": "near"}
    # a mule that must reach 3 m: near no longer counts for it, and far alone cannot relay and mule
    longer = task_from_table("t", {"relay": {"count": 1, "range_m": 5.0}, "mule": {"range_m": 3.0}}, {}, vectors)
    refused = form_team(longer, vectors, {}, ["far", "near", "deaf"]).assignment
    assert not refused.feasible
    assert "no coalition can cover resource 'radio' (all 3 agents together have 5, the task needs 8" in refused.reason


def test_a_fleet_without_a_lifter_is_infeasible_with_the_reason(tmp_path):
    text = _without(_without(FLEET, "heavy"), "lifter").replace(
        'name = "mule"\nmodule = "vehicles.quadrotor_participant"\nparams = { system_id = 6,',
        'name = "mule"\nmodule = "vehicles.quadrotor_participant"\nparams = { physics = { mass_kg = 0.72 }, system_id = 6,')
    with pytest.raises(ScenarioError) as caught:
        _scenario(text, tmp_path, "no-lifter.toml")
    message = str(caught.value)
    assert "infeasible" in message and "no coalition can cover resource 'lift'" in message
    assert "no vehicle left can hold lifter" in message and "lift >= 0.045 kg" in message


def test_a_lost_role_goes_to_a_free_vehicle_and_the_team_stays(tmp_path):
    task, vectors, found, team = _team(_scenario(FLEET, tmp_path))
    first = team.assignment
    relay = first.of_kind("relay")[0].vehicle
    second = replan(task, vectors, found, first, {relay: "test"}, 2.0, f"{relay} lost").assignment
    assert second.revision == 1 and second.feasible and second.lost == {relay: "test"}
    assert second.of_kind("relay")[0].vehicle not in first.members
    kept = [r for r in first.roles if r.vehicle != relay]
    assert all(second.role_of(r.vehicle).name == r.name for r in kept)
    # losing every vehicle able to lift leaves no coalition, and says why
    third = replan(task, vectors, found, second, {**second.lost, "heavy": "x", "lifter": "x", "mule": "x"},
                   3.0, "lifters lost").assignment
    assert not third.feasible and third.members == () and third.roles == ()
    assert "no vehicle left can hold lifter" in third.reason and third.revision == 2


def test_solve_scenario_prints_vectors_with_sources_and_roles(tmp_path, cli_here):
    path = tmp_path / "fleet.toml"
    path.write_text(FLEET)
    result = cli_here("coalition", "solve", "--scenario", str(path))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "heavy: flight 3.839 thrust/weight, lift 0.4884 kg, radio 13.64 m" in out
    assert "(participant 'heavy' physics.max_thrust_n)" in out and "rf_table_3_1" in out
    assert "lifter (lift): flight >= 2" in out and "Algorithm 5.2" in out and "MILP" in out
    assert "  lifter   heavy  " in out
    data = json.loads(cli_here("coalition", "solve", "--scenario", str(path), "--json").stdout)
    assert data["team"]["roles"]["lifter"] == "heavy"
    assert data["capabilities"]["lifter"]["lift"]["unit"] == "kg"


@pytest.mark.slow
def test_the_planner_replans_when_a_member_reports_a_failsafe(tmp_path):
    scenario = apply_overrides(_scenario(FLEET + FAILING, tmp_path), ["lifter.mavlink.params.COM_OBL_RC_ACT=4"])
    first = _team(scenario)[3].assignment
    assert first.role_of("lifter").name == "relay-1"  # the member the failing mission flies
    outcome = LocalBus(scenario, tmp_path / "out").run()
    assert outcome.error is None, outcome.error
    planner = outcome.summary["participants"]["planner"]
    revisions = planner["revisions"]
    assert [r["revision"] for r in revisions] == [0, 1]
    assert revisions[0]["roles"] == {r.name: r.vehicle for r in first.roles}
    replanned = revisions[1]
    assert replanned["feasible"] and "lifter" in replanned["lost"]
    # what a ground station sees first: PX4's STATUSTEXT (the CRITICAL HEARTBEAT follows within 1 s)
    assert "Failsafe: offboard control lost" in replanned["lost"]["lifter"] and "relay-1" in replanned["reason"]
    assert replanned["roles"]["relay-1"] in ("relays-0", "relays-1")
    assert {k: v for k, v in replanned["roles"].items() if k != "relay-1"} == {
        k: v for k, v in revisions[0]["roles"].items() if k != "relay-1"}
    # the failsafe came after the stream stopped (1 s) and the setpoint-loss timeout (1 s)
    assert 2.0 <= replanned["t_s"] <= 3.5


def test_the_loader_hands_the_planner_the_other_tables_after_overrides(tmp_path):
    scenario = _scenario(FLEET, tmp_path)
    planner = next(p for p in scenario.participants if p.name == "planner")
    assert set(planner.params["others"]) == {p.name for p in scenario.participants} - {"planner"}
    changed = apply_overrides(scenario, ["heavy.physics.max_thrust_n=3.0"])
    parsed = check_parameters(changed)["planner"]
    assert parsed.derived().vectors["heavy"]["lift"].amount < 0.2
    assert parsed.derived().team.assignment.role_of("heavy").name != "lifter"


def _frames(sysid, *messages):
    from vehicles.mav.codec import MavCodec
    codec = MavCodec(sysid, 1)
    return b"".join(codec.pack(m) for m in messages)


def _inbox(frames_by_sysid):
    from bridge.inbox import Inbox, Received
    from bridge.schemas.keys import mav_out
    return Inbox([Received("v", 0, mav_out(s), f, f, mav_out(s)) for s, f in frames_by_sysid.items()])


def test_loss_watch_reads_only_telemetry_rules():
    from pymavlink.dialects.v20 import common as mavlink

    from mission.coalition.watch import LossWatch
    from vehicles.mav import telemetry
    from vehicles.mav.px4_modes import FlightMode

    def beat(armed, failsafe=False, mode=FlightMode.OFFBOARD):
        return telemetry.heartbeat(mavlink.MAV_TYPE_QUADROTOR, mode, armed, failsafe)

    def battery(fraction):
        return mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 11000, 100, round(fraction * 100), 0, 0, 0, 0, 0, 0)

    watch = LossWatch({"a": 1, "b": 2, "c": 3, "d": 4}, battery_min=0.07, silence_s=3.0)
    ok = {1: _frames(1, beat(True), battery(0.5)), 2: _frames(2, beat(True)), 3: _frames(3, beat(True)),
          4: _frames(4, beat(True))}
    assert watch.observe(_inbox(ok), 1_000_000) == {}
    lost = watch.observe(_inbox({1: _frames(1, beat(True), battery(0.05)),  # battery at 5 %
                                 2: _frames(2, beat(True, failsafe=True, mode=FlightMode.AUTO_LAND)),
                                 3: _frames(3, beat(False))}), 2_000_000, done={"d"})
    assert set(lost) == {"a", "b", "c"}
    assert "SYS_STATUS battery 5%" in lost["a"]
    assert "MAV_STATE_CRITICAL (AUTO_LAND)" in lost["b"]
    assert "disarmed" in lost["c"]
    # d: disarmed after its phase was done is no loss; silent for more than 3 s is
    assert watch.observe(_inbox({4: _frames(4, beat(False))}), 3_000_000, done={"d"}) == {}
    lost = watch.observe(_inbox({}), 6_100_000)
    assert list(lost) == ["d"] and "no HEARTBEAT for 3.1 s" in lost["d"]
    assert watch.observe(_inbox({}), 9_000_000) == {}  # each vehicle is lost once


# two identical lifters declared out of name order and one rover: the planner's tables reach it
# in the scenario's order in process and with sorted keys on the multi-process bus
TIED = """
seed = 0
step_s = 0.01
duration_s = 0.05
[[participants]]
name = "zulu"
module = "vehicles.quadrotor_participant"
params = { system_id = 1, position = [0.0, 0.0, 0.0] }
[[participants]]
name = "alpha"
module = "vehicles.quadrotor_participant"
params = { system_id = 2, position = [1.0, 0.0, 0.0] }
[[participants]]
name = "rover"
module = "vehicles.rover_participant"
params = { system_id = 11, position = [2.0, 0.0, 0.0] }
[[participants]]
name = "planner"
module = "mission.coalition.planner"
[participants.params]
plots = false
[participants.params.roles]
sensor = { range_m = 0.3, speed_m_s = 0.2, target = "tau1" }
lift = { drop = [1.0, 1.0, 0.0] }
"""


@pytest.mark.slow
def test_the_roles_are_the_same_on_both_buses(tmp_path):
    from conftest import shared_run

    path = tmp_path / "tied.toml"
    path.write_text(TIED)
    roles = {}
    for bus, extra in (("bus", ()), ("local", ("--in-process",))):
        out, _ = shared_run(tmp_path / bus, str(path), *extra, timeout=120.0)
        planner = json.loads((out / "summary.json").read_text())["participants"]["planner"]
        roles[bus] = planner["revisions"]
    assert roles["bus"] == roles["local"]
    assert roles["local"][0]["roles"] == {"lifter": "alpha", "sensor": "rover"}


def test_the_planner_spares_a_member_whose_phase_is_done_and_replans_otherwise(tmp_path):
    from pymavlink.dialects.v20 import common as mavlink

    from bridge.participant import StepInfo, in_process
    from bridge.schemas.clock import Message
    from bridge.schemas.keys import mav_out
    from bridge.schemas.team import ROLES_KEY, PhaseEvent, RoleAssignment, phase_key
    from mission.coalition import planner
    from vehicles.mav import telemetry
    from vehicles.mav.px4_modes import FlightMode

    spec = next(p for p in _scenario(FLEET, tmp_path).participants if p.name == "planner")
    systems = {"heavy": 1, "lifter": 2, "relays-0": 3, "relays-1": 4, "mule": 6, "rovers-0": 11, "rovers-1": 12}

    def beats(armed_relay: bool):
        msgs = []
        for name, sysid in systems.items():
            armed = armed_relay if name == "lifter" else name in ("heavy", "mule")
            beat = telemetry.heartbeat(mavlink.MAV_TYPE_QUADROTOR, FlightMode.OFFBOARD, armed, False)
            msgs.append(Message(name, 0, mav_out(sysid), _frames(sysid, beat)))
        return msgs

    def run(done_phase):
        mounted = in_process(planner, "planner", spec.params, tmp_path)
        published = []
        for step, (t_s, extra) in enumerate([(0.0, []), (1.0, []), (2.0, done_phase)]):
            armed = t_s < 2.0
            mounted.step(StepInfo(step, round(t_s * 1e6), 10_000), beats(armed) + extra)
            published += [RoleAssignment.decode(p) for _, k, p in mounted.context.take_outbox()[2] if k == ROLES_KEY]
        return published

    # the lifter (relay-1) disarms at 2 s: lost while its relay phase is running ...
    replanned = run([])
    assert [a.revision for a in replanned] == [0, 1]
    assert "lifter" in replanned[1].lost and "disarmed" in replanned[1].lost["lifter"]
    assert replanned[1].role_of("lifter") is None and replanned[1].of_kind("relay")[0].vehicle.startswith("relays-")
    # ... not once the relay phase said done (the phase event of the same step counts)
    done = [Message("relays", 0, phase_key("relays"), PhaseEvent("relay", "done", 2.0).encode())]
    assert [a.revision for a in run(done)] == [0]


def test_solve_takes_a_file_or_a_scenario_not_both(tmp_path, cli_here):
    path = tmp_path / "fleet.toml"
    path.write_text(FLEET)
    for args in ((), (str(path), "--scenario", str(path))):
        result = cli_here("coalition", "solve", *args)
        assert result.returncode == 2 and result.stdout == ""
        assert "solve takes a fleet FILE or --scenario SCENARIO" in result.stderr
    without_roles = FLEET.split('[participants.params.roles]')[0].replace('plots = false', 'plots = false\nrequires = { radio = 1 }\nagents = { heavy = { radio = 0.5 }, lifter = { radio = 0.5 } }')
    path.write_text(without_roles)
    result = cli_here("coalition", "solve", "--scenario", str(path))
    assert result.returncode == 2 and "needs exactly one mission.coalition.planner with a roles table" in result.stderr
