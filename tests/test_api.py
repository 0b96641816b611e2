"""The Python API and its pytest fixture: step a run, read states and keys, talk MAVLink.

``lift`` stepped to 5 s through the fixture gives quad1's altitude of lift's own
``quad1.csv`` at that step and the vehicle's MAVLink telemetry (armed, OFFBOARD, its
LOCAL_POSITION_NED against the true state), the same values on a second run, and leaves no
process or socket behind. A lone quadrotor armed and taken off by the test's own MAVLink
calls climbs to the altitude asked. The fixture works in a user's own test file loaded as
the plugin is (its ``pytest11`` entry point, ``-p skyground``), on both buses, leaving no
process behind, and bad input gets one clear error.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import skyground
from bridge.participant import PublishError
from bridge.scenario import ScenarioError
from bridge.scenario import load as scenario_load
from bridge.schemas.state import BodyState
from conftest import REPO, read_summary, skyground_processes
from skyground.pytest_plugin import skyground_sim  # noqa: F401 (the fixture, also without the entry point)
from vehicles.mav.px4_modes import FlightMode

LONE_QUAD = """
name = "lone-quad"
step_s = 0.01
duration_s = 10.0
[[participants]]
name = "quad"
module = "vehicles.quadrotor_participant"
[participants.params]
system_id = 1
"""


def _children() -> list[int]:
    """PIDs of the live child processes of this process (from /proc)."""
    me, found = os.getpid(), []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == me and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def _sockets() -> int:
    """Open sockets of this process (a zenoh session holds some)."""
    count = 0
    for fd in Path("/proc/self/fd").iterdir():
        try:
            count += os.readlink(fd).startswith("socket:")
        except OSError:
            continue
    return count


def _lift_to_5s(skyground_sim) -> tuple[BodyState, object, Path]:
    sim = skyground_sim("lift", seed=0)
    quad = sim.mavlink("quad1")  # before step 0: it hears every frame from the start
    assert sim.run_until(5.0) == 500
    assert (sim.steps, sim.t_s) == (500, 5.0)
    state = sim.state("quad1")
    assert state.t_us == 5_000_000  # the state at the end of the last step computed
    sim.close()
    return state, quad, sim.out_dir


@pytest.mark.slow
def test_lift_stepped_to_5s_matches_its_csv_and_telemetry_and_repeats(skyground_sim):
    children, sockets = _children(), _sockets()
    state, quad, out = _lift_to_5s(skyground_sim)
    rows = {row["t_s"]: row for row in csv.DictReader((out / "quad1.csv").open())}
    assert float(rows["5.0"]["z_m"]) == state.position[2]  # the vehicle's own record at that step
    assert state.position[2] > 0.3  # lift has the quad in the air by 5 s
    assert quad.armed and quad.mode is FlightMode.OFFBOARD  # HEARTBEAT of the vehicle
    position = quad.local_position  # LOCAL_POSITION_NED, as ENU
    assert 4_900_000 <= position.t_us <= 5_000_000
    assert abs(position.position_m[2] - state.position[2]) < 0.1  # lab realism: an estimate
    summary = read_summary(out)
    assert (summary["steps"], summary["error"], summary["stopped_by_user"]) == (500, None, True)
    assert summary["participants"]["api"]["module"] == "skyground.api_participant"
    again, quad_again, _ = _lift_to_5s(skyground_sim)
    assert np.array_equal(again.position, state.position) and np.array_equal(again.velocity, state.velocity)
    assert np.array_equal(quad_again.local_position.position_m, position.position_m)
    assert (_children(), _sockets()) == (children, sockets)  # no process, no zenoh session left


def _climb(sim) -> tuple[object, int, int]:
    quad = sim.mavlink("quad")
    while quad.heartbeat is None and sim.step():
        pass
    arm = quad.arm()
    while not quad.result(arm).done and sim.step():
        pass
    takeoff = quad.takeoff(3.0)  # above MIS_TAKEOFF_ALT (2.5 m), which PX4 raises a lower one to
    sim.run_until(8.0)
    return quad, arm, takeoff


@pytest.mark.slow
def test_own_mavlink_calls_take_a_lone_quad_off_deterministically(skyground_sim, tmp_path):
    scenario = tmp_path / "lone-quad.toml"
    scenario.write_text(LONE_QUAD)
    quad, arm, takeoff = _climb(skyground_sim(scenario))
    assert quad.result(arm).accepted and quad.result(takeoff).accepted
    assert quad.armed
    assert abs(quad.local_position.position_m[2] - 3.0) < 0.1
    again, _, _ = _climb(skyground_sim(scenario))
    assert np.array_equal(again.local_position.position_m, quad.local_position.position_m)
    assert again.results() == quad.results()


def test_publish_reaches_the_bus_with_the_next_step(skyground_sim):
    sim = skyground_sim("pingpong", publishes=["mission/api/note"], overrides={"duration_s": 0.05})
    with pytest.raises(PublishError, match="mission/api/other"):
        sim.publish("mission/api/other", b"x")
    sim.publish("mission/api/note", b"hello")
    assert sim.latest("mission/api/note", None) is None
    sim.step()  # published with step 0, every participant's input at step 1
    assert sim.latest("mission/api/note") == b"hello"
    assert sim.step(100) == 4  # the duration ends the run: 5 steps in all
    assert sim.ended and sim.summary()["steps"] == 5
    assert sim.summary()["stopped_by_user"] is False


def test_bad_input_is_one_clear_error(skyground_sim, tmp_path):
    with pytest.raises(ScenarioError, match="no-such-scenario"):
        skyground.open("no-such-scenario")
    with pytest.raises(ScenarioError, match="'alpha' is a participant"):
        skyground.open("pingpong", name="alpha", out=tmp_path / "a")
    with pytest.raises(ScenarioError, match="bogus"):
        skyground.open("pingpong", overrides={"bogus": 1}, out=tmp_path / "b")
    secure = tmp_path / "secure.toml"
    secure.write_text(LONE_QUAD + '\n[bus.security]\ntls = "certs"\n')
    with pytest.raises(ScenarioError, match="secure run.*in_process=True"):
        skyground.open(secure, in_process=False, out=tmp_path / "c")
    assert not (tmp_path / "c").exists()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(ScenarioError, match="not empty"):
        skyground.open("pingpong", out=tmp_path / "full")
    sim = skyground_sim("pingpong", overrides={"duration_s": 0.02})
    with pytest.raises(KeyError, match="no MAVLink vehicle 'quad1'.*vehicles: none"):
        sim.mavlink("quad1")
    with pytest.raises(KeyError, match="no state of 'alpha'"):
        sim.state("alpha")


def test_the_plugin_is_declared_and_typed():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["entry-points"]["pytest11"] == {"skyground": "skyground.pytest_plugin"}
    assert (REPO / "skyground" / "py.typed").is_file()


USER_TEST = '''
import pytest

@pytest.mark.parametrize("in_process", [True, False], ids=["in-process", "multi-process"])
def test_lift(skyground_sim, in_process):
    sim = skyground_sim("lift", seed=0, in_process=in_process, overrides={"lift.plots": False})
    quad = sim.mavlink("quad1")
    sim.run_until(5.0)
    assert sim.state("quad1").position[2] > 0.3
    assert quad.armed and quad.local_position.position_m[2] > 0.3
'''


@pytest.mark.slow
def test_a_users_own_test_file_gets_the_fixture_on_both_buses(tmp_path, no_leftover_processes):
    mark = os.environ["SKYGROUND_TEST_MARK"]
    (tmp_path / "test_user.py").write_text(USER_TEST)
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    # the plugin by its pytest11 entry point, nothing else installed (this checkout's code)
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    user = subprocess.Popen([sys.executable, "-m", "pytest", "-q", "-p", "skyground", "--basetemp",
                             str(tmp_path / "base"), "test_user.py"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    most = 0  # the most processes of the user's pytest seen at once: itself, a launcher, participants
    while user.poll() is None:
        most = max(most, len(skyground_processes(mark)))
        time.sleep(0.05)
    output = user.stdout.read()
    assert user.returncode == 0, output
    assert "2 passed" in output
    assert most == 2 + len(scenario_load("lift").participants)  # the multi-process run was real
    assert skyground_processes(mark) == []  # and nothing of it outlived pytest
    for bus, steps in (("in_process", 500), ("multi_process", 501)):  # closed at teardown
        summary = read_summary(tmp_path / "base" / f"test_lift_{bus}_0" / "lift-0")
        assert (summary["steps"], summary["error"]) == (steps, None)
    assert not (tmp_path / "runs").exists()


def _doc_example() -> str:
    """The first Python block of docs/sdk.md's "Driving a simulation from Python"."""
    text = (REPO / "docs" / "sdk.md").read_text().split("## Driving a simulation from Python", 1)[1]
    return text.split("```python\n", 1)[1].split("```", 1)[0]


@pytest.mark.slow
def test_the_docs_example_runs(tmp_path):
    done = subprocess.run([sys.executable, "-c", _doc_example()], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert done.returncode == 0, done.stderr
    assert "t = 5 s: quad1 at z = " in done.stdout and "armed True, mode OFFBOARD" in done.stdout
    assert "'LOCAL_POSITION_NED'" in done.stdout  # latest("mav/1/out"): the frames decoded
    assert "500 steps; outputs in runs/lift-api" in done.stdout
    assert (tmp_path / "runs" / "lift-api" / "quad1.csv").is_file()
