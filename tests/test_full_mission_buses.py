"""A role taken at run time and handed over, on real processes over zenoh and in process:
the same vehicles fly, with the same bytes on both buses."""

from __future__ import annotations

import json

import pytest

from conftest import REPO, shared_run

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

# two quadrotors; the scripted planner gives relay-1 to quads-0, then at 1 s to quads-1;
# the phase flies the small takeoff example on whichever holds it
SCENARIO = f"""
seed = 3
step_s = 0.01
duration_s = 3.0
[bus]
timeout_s = 60.0
join_timeout_s = 120.0
[[participants]]
name = "quads"
module = "vehicles.quadrotor_participant"
params = {{ count = 2, system_id = 7, positions = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]] }}
[[participants]]
name = "base"
module = "vehicles.fixed_participant"
params = {{ kind = "base_station", position = [-1.0, 0.0, 0.0] }}
[[participants]]
name = "planner"
module = "{REPO / "tests" / "team_script.py"}"
[participants.params]
fleet = ["quads-0", "quads-1"]
[[participants.params.revisions]]
roles = {{ relay-1 = {{ kind = "relay", vehicle = "quads-0" }} }}
[[participants.params.revisions]]
at_s = 1.0
reason = "quads-0 lost"
lost = {{ quads-0 = "silent" }}
roles = {{ relay-1 = {{ kind = "relay", vehicle = "quads-1" }} }}
[[participants]]
name = "relay1"
module = "mission.team.role_taker"
[participants.params]
module = "mission.takeoff_hold"
role = "relay-1"
params = {{ system_id = "{{role.system_id}}", arm_at_s = 0.2, altitude_m = 1.0 }}
[[participants]]
name = "timeline"
module = "mission.team.timeline"
params = {{ plots = false }}
"""


def _files(out):
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file() and p.parts[len(out.parts)] != "logs" and p.name != "summary.json"}


@pytest.mark.slow
def test_the_hand_over_flies_the_same_on_both_buses(tmp_path):
    scenario = tmp_path / "handover.toml"
    scenario.write_text(SCENARIO)
    outs = {bus: shared_run(tmp_path / bus, str(scenario), *extra, timeout=240.0)[0]
            for bus, extra in (("bus", ()), ("local", ("--in-process",)))}
    a, b = _files(outs["bus"]), _files(outs["local"])
    assert "quads-1.tlog" in a and sorted(a) == sorted(b)
    assert [f for f in a if a[f] != b[f]] == []
    parts = [json.loads((outs[k] / "summary.json").read_text())["participants"] for k in ("bus", "local")]
    assert parts[0] == parts[1]
    quads = parts[0]["quads"]["vehicles"]
    # the first holder armed at 0.2 s; the second from the hand-over at 1.01 s, with its own system id
    assert quads["quads-0"]["armed_time_s"] > 2.5 and quads["quads-1"]["armed_time_s"] > 1.0
    assert quads["quads-1"]["armed_time_s"] < 2.0 and quads["quads-1"]["max_altitude_m"] > 0.2
    taking = parts[0]["relay1"]["role_taking"]
    assert taking["vehicle"] == "quads-1" and [h["vehicle"] for h in taking["handed_over"]] == ["quads-0"]
    assert parts[0]["timeline"]["replans"] == 1
