"""The Python API on the real multi-process bus: the same values as in-process, no process left.

``lift`` stepped to 5 s from Python gives quad1's state and its MAVLink telemetry bit for
bit equal on the in-process bus and on the multi-process bus (lockstep is deterministic;
only the transport differs), while the multi-process run has its launcher and every
participant as processes of their own. Whichever way the caller lets go of the run (an
exception in the ``with`` block, dropping the simulation, Ctrl-C in a script's step loop)
the run is finished with its ``summary.json`` and no process of it is left. The run waits
for a caller that pauses longer than the bus timeout. A participant
that fails ends the run with :class:`skyground.RunFailed` naming it, the step and its error.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import skyground
from bridge.scenario import ScenarioError, load
from conftest import REPO, read_summary, skyground_processes
from skyground.pytest_plugin import skyground_sim  # noqa: F401 (the fixture, also without the entry point)
from vehicles.mav.px4_modes import FlightMode

NO_PLOTS = {"lift.plots": False}  # the figures at close take a second and show nothing here


def _processes(scenario: str) -> int:
    """Processes of a multi-process run of ``scenario``: the launcher, one per participant."""
    return 1 + len(load(scenario).participants)


class _Stop(Exception):
    """The test's own exception inside a ``with`` block."""


def _lift_at_5s(sim: skyground.Simulation) -> tuple:
    quad = sim.mavlink("quad1")  # before step 0: it hears every frame from the start
    assert sim.run_until(5.0) == 500 and sim.t_s == 5.0
    return sim.state("quad1"), quad


@pytest.mark.slow
def test_lift_at_5s_is_the_same_on_both_buses_and_leaves_no_process(skyground_sim, tmp_path,
                                                                      no_leftover_processes):
    mark = os.environ["SKYGROUND_TEST_MARK"]
    state, quad = _lift_at_5s(skyground_sim("lift", seed=0, overrides=NO_PLOTS))
    assert skyground_processes(mark) == []  # in-process: nothing started
    out = tmp_path / "multi"
    with pytest.raises(_Stop), skyground.open("lift", seed=0, out=out, in_process=False, overrides=NO_PLOTS) as sim:
        assert len(skyground_processes(mark)) == _processes("lift")  # the run is there while open
        bus_state, bus_quad = _lift_at_5s(sim)
        raise _Stop
    assert skyground_processes(mark) == []  # the exception closed the run: all reaped
    assert bus_state.t_us == state.t_us == 5_000_000
    assert np.array_equal(bus_state.position, state.position) and np.array_equal(bus_state.velocity, state.velocity)
    assert state.position[2] > 0.3  # quad1 in the air
    assert bus_quad.armed and quad.armed and bus_quad.mode is quad.mode is FlightMode.OFFBOARD
    assert bus_quad.local_position.t_us == quad.local_position.t_us
    assert np.array_equal(bus_quad.local_position.position_m, quad.local_position.position_m)
    summary = read_summary(out)
    # closed early: the others computed step 500 when tick 500 reached the caller
    assert (summary["steps"], summary["error"], summary["stopped_by_user"]) == (501, None, True)
    assert summary["barrier"]["mode"] == "tick" and "api" in summary["participants"]
    assert (out / "logs" / "quad1.log").is_file() and (out / "logs" / "launcher.log").read_text() == ""
    in_process_out = tmp_path / "lift-0"  # the fixture's run
    assert (out / "scenario.toml").read_bytes() == (in_process_out / "scenario.toml").read_bytes()


SCRIPT = """
import sys, time
import skyground

TIMEOUT_S, PAUSE_S = 1.0, 2.5

dropped = skyground.open("pingpong", out=sys.argv[1], in_process=False)
dropped.step(10)
dropped = None  # garbage: the finalizer closes the run
print("dropped", flush=True)
sim = skyground.open("pingpong", out=sys.argv[2], in_process=False,
                     overrides={"duration_s": float("inf"), "bus.timeout_s": TIMEOUT_S})
sim.step(10)
# the caller thinks for longer than the bus timeout: neither the coordinator's wait for its
# done nor the other participants' wait for the next tick may call that a hang
time.sleep(PAUSE_S)
sim.step(10)
print("stepping", flush=True)
while True:
    sim.step()
"""


@pytest.mark.slow
def test_a_dropped_simulation_a_pause_and_ctrl_c_in_a_script_leave_no_process(tmp_path, no_leftover_processes):
    mark = os.environ["SKYGROUND_TEST_MARK"]
    dropped, interrupted = tmp_path / "dropped", tmp_path / "interrupted"
    # its own process group, as a shell runs a foreground job: Ctrl-C is SIGINT to that group
    script = subprocess.Popen([sys.executable, "-c", SCRIPT, str(dropped), str(interrupted)], cwd=tmp_path,
                              env=dict(os.environ, PYTHONPATH=str(REPO)), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, process_group=0)
    try:
        assert script.stdout.readline() == "dropped\n"
        assert read_summary(dropped)["steps"] == 11 and read_summary(dropped)["error"] is None
        assert script.stdout.readline() == "stepping\n"
        assert len(skyground_processes(mark)) == 1 + _processes("pingpong")  # the script and its run
        os.killpg(script.pid, signal.SIGINT)
        _, err = script.communicate(timeout=60)
    finally:
        if script.poll() is None:
            script.kill()
    assert script.returncode == -signal.SIGINT and err.rstrip().endswith("KeyboardInterrupt"), err
    summary = read_summary(interrupted)
    assert summary["steps"] > 20 and summary["error"] is None and summary["stopped_by_user"] is True
    deadline = time.monotonic() + 1.0  # the script's exit is the last of its run's
    while skyground_processes(mark) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert skyground_processes(mark) == []


BOOM = """
class Boom:
    publishes = ()
    subscribes = ()

    def __init__(self, context):
        if context.seed == 13:
            raise ValueError("seed 13 is unlucky")
        self.context = context

    def step(self, info, inbox):
        if info.step == 5:
            raise RuntimeError("boom at step 5")


def create(context):
    return Boom(context)
"""


@pytest.mark.parametrize("in_process", [True, pytest.param(False, marks=pytest.mark.slow)],
                         ids=["in-process", "multi-process"])
def test_a_participant_failing_is_run_failed_naming_it(tmp_path, in_process, no_leftover_processes):
    (tmp_path / "boom.py").write_text(BOOM)
    (tmp_path / "boom.toml").write_text('name = "boom"\nduration_s = 1.0\n'
                                        '[[participants]]\nname = "boom"\nmodule = "boom.py"\n')
    sim = skyground.open(tmp_path / "boom.toml", out=tmp_path / "out", in_process=in_process)
    with pytest.raises(skyground.RunFailed, match=r"'boom'.* at step 5.*RuntimeError\('boom at step 5'\)"):
        sim.step(20)
    assert sim.ended and sim.steps == 5 and sim.step() == 0
    summary = read_summary(tmp_path / "out")
    assert summary["steps"] == 5 and "'boom'" in summary["error"] and summary["completed"] is False
    assert sim.summary() == summary
    # refusing to start: a scenario error, as `skyground run` says it with exit code 2
    with pytest.raises(ScenarioError, match=r"boom.*'boom'.*seed 13 is unlucky"):
        skyground.open(tmp_path / "boom.toml", seed=13, out=tmp_path / "refused", in_process=in_process)
    assert skyground_processes(os.environ["SKYGROUND_TEST_MARK"]) == []
