"""The one-hop barrier (docs/bus.md) with real processes and a real zenoh bus.

Under the barrier, participants start step k+1 on each other's dones instead of waiting
for the coordinator's tick. These tests hold it to the lockstep contract: what every
participant receives, and every output byte, is what the tick path gives; a hung or
killed participant still ends the run at its step; Ctrl-C still stops everyone at one
step. The tick path itself keeps its own tests (test_bus_lockstep.py, the netns tests).
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from bridge.barrier import ONE_HOP_MAX_PARTICIPANTS, BarrierMode, barrier_mode
from bridge.exit_codes import EXIT_OK
from bridge.launcher import LaunchOptions, launch
from bridge.runner import Deafness, Faults
from bridge.scenario import load
from bus_helpers import assert_lockstep, deterministic, failing_run, interrupted_run, outputs
from conftest import REPO, read_summary, run_cli

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

BURSTS = {"alpha": 3, "bravo": 5, "charlie": 1}


def _scenario(folder: Path, duration: str = "8.0", barrier: str = "auto", external: str = "") -> Path:
    path = folder / "trio.toml"
    text = f'duration_s = {duration}\nseed = 3\n[bus]\nbarrier = "{barrier}"\n'
    for name, burst in BURSTS.items():
        text += f'[[participants]]\nname = "{name}"\nmodule = "mission.pingpong"\nparams = {{ burst = {burst} }}\n'
        if name == external:
            text += "external = true\n"
    path.write_text(text)
    return path


def _outputs(folder: Path) -> dict[str, bytes]:
    """Outputs but the summary (compared without its timings) and scenario.toml: the runs
    compared differ in bus.barrier by construction (checked in the first test)."""
    files = outputs(folder, with_summary=False)
    del files["scenario.toml"]
    return files


@pytest.mark.slow
def test_one_hop_barrier_delivers_exactly_what_ticks_deliver(tmp_path):
    runs = {}
    for barrier in ("auto", "tick"):
        out = tmp_path / barrier
        scenario = _scenario(tmp_path, barrier=barrier)
        result = run_cli("run", str(scenario), "--out", str(out), "--no-progress")
        assert result.returncode == 0, result.stderr
        runs[barrier] = (read_summary(out), _outputs(out))
    (hop, hop_files), (tick, tick_files) = runs["auto"], runs["tick"]
    assert hop["steps"] == tick["steps"] == 800
    assert_lockstep(hop)
    assert_lockstep(tick)
    # the barrier really carried the run: most steps started without a tick
    assert hop["barrier"]["mode"] == "one-hop" and hop["barrier"]["grants_sent"] > 0
    assert hop["barrier"]["ticks_sent"] < hop["steps"] / 4, hop["barrier"]
    assert tick["barrier"] == {"mode": "tick", "ticks_sent": tick["barrier"]["ticks_sent"], "grants_sent": 0,
                              "report_requests": 0, "dones_received": tick["barrier"]["dones_received"],
                              "dones_refused": {}}
    # the coordinator followed checkpoint dones only (CHECKPOINT_STEPS apart), no stall
    assert hop["barrier"]["report_requests"] == 0
    assert hop["barrier"]["dones_received"] < len(BURSTS) * hop["steps"] / 4, hop["barrier"]
    assert tick["barrier"]["dones_received"] >= len(BURSTS) * (tick["steps"] + 1)
    assert tick["barrier"]["ticks_sent"] >= tick["steps"] + 1
    assert deterministic(hop) == deterministic(tick)
    assert hop_files == tick_files
    # the resolved scenarios differ in the barrier asked for, and only there
    hop_toml, tick_toml = ((tmp_path / b / "scenario.toml").read_text().splitlines() for b in ("auto", "tick"))
    assert [(a, b) for a, b in zip(hop_toml, tick_toml) if a != b] == [('barrier = "auto"', 'barrier = "tick"')]


@pytest.mark.slow
def test_hung_participant_under_one_hop_barrier_is_named_at_its_step(tmp_path):
    result, summary = failing_run(str(_scenario(tmp_path, duration="60")), tmp_path / "run",
                                  "bravo.hang_at_step=300", "bus.timeout_s=2")
    assert "participant(s) bravo did not finish step 300 within 2 s" in result.stderr
    assert summary["steps"] == 300 and summary["completed"] is False
    assert summary["barrier"]["mode"] == "one-hop"
    assert summary["barrier"]["report_requests"] >= 1  # found among checkpoint dones


@pytest.mark.slow
def test_killed_participant_under_one_hop_barrier_is_named_at_its_step(tmp_path):
    result, summary = failing_run(str(_scenario(tmp_path, duration="60")), tmp_path / "run",
                                  "charlie.kill_self_at_step=250", "bus.timeout_s=5")
    match = re.search(r"participant 'charlie' was killed by SIGKILL at step (\d+)", result.stderr)
    assert match, result.stderr
    # The named step is the one the run could not complete. Under the barrier charlie
    # starts step 250 on the others' dones, so its own done 249 may still be in flight
    # when it dies (with ticks it had to be delivered first): 249 or 250, never earlier.
    step = int(match.group(1))
    assert step in (249, 250)
    assert summary["steps"] == step and summary["completed"] is False


@pytest.mark.slow
def test_ctrl_c_under_one_hop_barrier_stops_everyone_at_one_step(tmp_path):
    summary = interrupted_run(str(_scenario(tmp_path, duration="inf")), tmp_path / "out", 2.0)
    assert summary["barrier"]["mode"] == "one-hop" and summary["steps"] > 100
    # every participant received every message sent before the stop step: one stop step
    assert_lockstep(summary)


def test_one_hop_barrier_only_where_it_can_work(tmp_path):
    def scenario(**kwargs):
        return load(str(_scenario(tmp_path, **kwargs)))

    assert barrier_mode(scenario()) is BarrierMode.ONE_HOP
    assert barrier_mode(scenario(barrier="tick")) is BarrierMode.TICK
    # an external participant may sit on another host, out of reach of the others
    assert barrier_mode(scenario(external="bravo")) is BarrierMode.TICK
    # pacing: a grant would let participants run ahead of the wall clock
    assert barrier_mode(replace(scenario(), rtf=1.0)) is BarrierMode.TICK
    many = replace(scenario(), participants=scenario().participants * 2)
    assert len(many.participants) > ONE_HOP_MAX_PARTICIPANTS and barrier_mode(many) is BarrierMode.TICK


def test_bad_barrier_value_is_a_one_line_error(tmp_path):
    result = run_cli("run", str(_scenario(tmp_path, barrier="fast")), "--out", str(tmp_path / "o"))
    assert result.returncode == 2
    assert "bus.barrier: must be one of auto, tick, got 'fast'" in result.stderr


OBSERVER_SCRIPT = """
import json, sys, time, zenoh
endpoint, discovery_s, window_s, expected = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), set(sys.argv[4:])
config = zenoh.Config()
config.insert_json5("mode", '"peer"')
config.insert_json5("connect/endpoints", json.dumps([endpoint]))
config.insert_json5("listen/endpoints", "[]")
config.insert_json5("scouting/multicast/enabled", "false")
seen = {}
def on_sample(sample):
    key = str(sample.key_expr).split("/", 2)[2]  # drop sg/<run>/
    seen[key] = seen.get(key, 0) + 1
with zenoh.open(config) as session:
    session.declare_subscriber("sg/*/ping/**", on_sample)
    # discovery: the participants learn of this subscriber through the coordinator's
    # gossip (seconds on a loaded host); the counting window starts once each has put
    deadline = time.monotonic() + discovery_s
    while not expected <= set(seen) and time.monotonic() < deadline:
        time.sleep(0.02)
    start = dict(seen)
    time.sleep(window_s)
    end = dict(seen)
print(json.dumps({key: count - start.get(key, 0) for key, count in end.items()}))
"""


def _wait_listening(endpoint: str, run: subprocess.Popen, timeout_s: float = 60.0) -> None:
    """Wait until the run accepts TCP connections on ``endpoint`` (``tcp/<host>:<port>``)."""
    host, port = endpoint.removeprefix("tcp/").rsplit(":", 1)
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            socket.create_connection((host, int(port)), timeout=1.0).close()
            return
        except OSError:
            assert run.poll() is None, "the run ended before it listened"
            assert time.monotonic() < deadline, f"the run never listened on {endpoint}"
            time.sleep(0.05)


@pytest.mark.parametrize("barrier", ["auto", "tick"])
@pytest.mark.slow
def test_observer_sees_data_keys_without_slowing_or_changing_the_run(tmp_path, barrier):
    from bridge.connection import free_loopback_endpoint

    endpoint = free_loopback_endpoint()
    out = tmp_path / "run"
    run = subprocess.Popen(
        [sys.executable, "-m", "skyground", "run", str(_scenario(tmp_path, duration="40", barrier=barrier)),
         "--out", str(out), "--no-progress", "--listen", endpoint],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        _wait_listening(endpoint, run)
        keys = [f"ping/{name}" for name in BURSTS]
        observer = subprocess.run([sys.executable, "-c", OBSERVER_SCRIPT, endpoint, "20.0", "2.0", *keys],
                                  capture_output=True, text=True, timeout=60)
        _, stderr = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 0, stderr
    assert observer.returncode == 0, observer.stderr
    seen = json.loads(observer.stdout)
    # every participant's data key reached the observer, many steps' worth each in 2 s
    assert set(seen) == {f"ping/{name}" for name in BURSTS}, seen
    assert all(count >= 50 for count in seen.values()), seen
    summary = read_summary(out)
    assert_lockstep(summary)
    assert summary["barrier"]["mode"] == ("one-hop" if barrier == "auto" else "tick")


@pytest.mark.parametrize("from_step", [0, 300])
@pytest.mark.slow
def test_participant_that_cannot_hear_a_peer_falls_back_to_ticks(tmp_path, from_step):
    """alpha stops hearing bravo's dones (a failed link between the two, the coordinator's
    links fine): it waits; the coordinator's 1 s re-send (from step 0) or, under a grant,
    its REPORT round after 0.5 s without a checkpoint brings the tick, alpha's done says
    it lacked a done, and the run goes on on ticks: same outputs, nothing lost."""
    runs = {}
    deaf = Faults(deaf=(Deafness(listener="alpha", peer="bravo", from_step=from_step),))
    for barrier, faults in (("auto", deaf), ("tick", None)):
        out = tmp_path / barrier
        scenario = load(str(_scenario(tmp_path, duration="6", barrier=barrier)))
        outcome = launch(scenario, LaunchOptions(out_dir=out, faults=faults))
        assert outcome.exit_code == EXIT_OK, outcome.error
        runs[barrier] = (read_summary(out), _outputs(out))
    (hop, hop_files), (tick, tick_files) = runs["auto"], runs["tick"]
    assert_lockstep(hop)
    assert deterministic(hop) == deterministic(tick) and hop_files == tick_files
    # from the failure on, every step went out as a tick: at most one window ran on dones
    assert hop["barrier"]["ticks_sent"] >= hop["steps"] - from_step - 40, hop["barrier"]
    if from_step == 0:  # deaf from the start: no grant was ever earned
        assert hop["barrier"]["grants_sent"] == 0
    else:  # the stall among checkpoint dones was found by asking everyone where they stand
        assert hop["barrier"]["report_requests"] >= 1


@pytest.mark.slow
def test_slow_participant_under_checkpoint_dones_is_waited_for_not_failed(tmp_path):
    """bravo takes 0.12 s a step, longer than the checkpoint stall (half of the 0.3 s
    timeout): the coordinator keeps asking everyone where they stand (REPORT rounds),
    bravo answers after its step, and the run completes as on the tick path."""
    text = 'duration_s = 0.3\nseed = 3\n[bus]\ntimeout_s = 0.3\n'
    for name, params in (("alpha", "{ burst = 3 }"), ("bravo", "{ burst = 5, work_us = 120000 }")):
        text += f'[[participants]]\nname = "{name}"\nmodule = "mission.pingpong"\nparams = {params}\n'
    (tmp_path / "slow.toml").write_text(text)
    runs = {}
    for barrier in ("auto", "tick"):
        out = tmp_path / barrier
        result = run_cli("run", str(tmp_path / "slow.toml"), "--out", str(out), "--no-progress",
                         "--set", f"bus.barrier={barrier}")
        assert result.returncode == 0, result.stderr
        runs[barrier] = (read_summary(out), _outputs(out))
    (hop, hop_files), (tick, tick_files) = runs["auto"], runs["tick"]
    assert_lockstep(hop)
    assert deterministic(hop) == deterministic(tick) and hop_files == tick_files
    assert hop["barrier"]["grants_sent"] >= 1 and hop["barrier"]["report_requests"] >= 1, hop["barrier"]
