"""Every bundled scenario runs through the real CLI, briefly, so none can rot.

Each one is run for half a simulated second (50 steps of 10 ms) as fast as possible,
whatever its own duration and pacing; the scenario tests of each subsystem judge the
outcomes of full-length runs. A scenario another module already runs on the multi-process
bus (the lift family whole, coalition-relays for 3 s, relay-single, optical-tracking and
lift-fmu for their first seconds; conftest.py) is checked on that run instead of being
started again. Scenarios with a MAVLink UDP endpoint get free loopback
ports, so a run does not collide with another test or a ground tool on 14550.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from bridge.scenario import bundled_scenarios, load
from conftest import BUS_RUNS_SHORT_S, REPO, SHARED_RUN_GROUPS, read_summary

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

DURATION_S = 0.5
UDP_MODULE = "bridge.mavlink_udp"


def _skyground() -> str:
    """The installed console script of the interpreter running the tests."""
    found = shutil.which("skyground", path=str(Path(sys.executable).parent)) or shutil.which("skyground")
    assert found, "the skyground command is not installed (pip install -e .)"
    return found


def _free_udp_block(size: int) -> int:
    """First of ``size`` consecutive UDP ports free on loopback right now."""
    for _ in range(100):
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM)]
        try:
            socks[0].bind(("127.0.0.1", 0))
            base = socks[0].getsockname()[1]
            if base + size > 65536:
                continue
            for port in range(base + 1, base + size):
                socks.append(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
                socks[-1].bind(("127.0.0.1", port))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise AssertionError(f"no {size} consecutive free UDP ports on loopback")


def _port_overrides(scenario) -> list[str]:
    """``--set`` values moving every MAVLink UDP endpoint onto free loopback ports.

    Instance i of an endpoint binds ``*_local_port + i`` and the API link sends to
    ``api_remote_port + i``, so each port kind gets a block as long as the vehicle list.
    """
    sets = []
    for spec in scenario.participants:
        if spec.module != UDP_MODULE:
            continue
        n = len(spec.params.get("vehicles", [1]))
        base = _free_udp_block(4 * n)
        ports = {"gcs_local_port": base, "api_local_port": base + n,
                 "gcs_remote_port": base + 2 * n, "api_remote_port": base + 3 * n}
        sets += [f"{spec.name}.{key}={port}" for key, port in ports.items()]
    return sets


def test_bundled_scenarios_are_found():
    # an empty list would leave the parametrized test below with nothing to run, silently
    assert len(bundled_scenarios()) >= 1
    assert all(path.is_file() for path in bundled_scenarios().values())


def _shared_run(request, name):
    """(folder, simulated seconds) of a multi-process run of ``name`` that other modules
    judge too (conftest.py), or None: such a scenario is not started a second time here."""
    if name in BUS_RUNS_AT_FULL_LENGTH:
        return request.getfixturevalue("bundled_bus_run")(name)[0], load(name).duration_s
    if name == "coalition-relays":
        from conftest import COALITION_SHORT_S
        return request.getfixturevalue("coalition_relays_short_runs")["bus"], float(COALITION_SHORT_S)
    if name in BUS_RUNS_SHORT:
        return request.getfixturevalue(BUS_RUNS_SHORT[name]), float(BUS_RUNS_SHORT_S[name])
    return None


# run whole on the multi-process bus by test_lift_scenarios.py (as fast as possible, no
# UDP endpoint): their checks below read those runs
BUS_RUNS_AT_FULL_LENGTH = ("lift", "lift-no-switching", "lift-no-viapoint", "lift-unknown-mass", "lift-no-estimator")
# their first seconds on the multi-process bus, judged by their own modules (conftest.py)
BUS_RUNS_SHORT = {"relay-single": "relay_single_bus_run", "optical-tracking": "optical_tracking_bus_run",
                  "lift-fmu": "lift_fmu_bus_run"}


def _cases() -> list:
    """Every bundled scenario; one judged from a shared run goes with that run's group."""
    groups = (dict.fromkeys(BUS_RUNS_AT_FULL_LENGTH, SHARED_RUN_GROUPS["bundled_bus_run"])
              | {"coalition-relays": SHARED_RUN_GROUPS["coalition_relays_short_runs"]}
              | {name: SHARED_RUN_GROUPS[fixture] for name, fixture in BUS_RUNS_SHORT.items()})
    return [pytest.param(name, marks=pytest.mark.xdist_group(groups[name])) if name in groups else name
            for name in sorted(bundled_scenarios())]


@pytest.mark.parametrize("name", _cases())
@pytest.mark.slow
def test_bundled_scenario_runs_briefly(tmp_path, name, request):
    scenario = load(name)
    shared = _shared_run(request, name)
    if shared is not None:
        out, duration_s = shared
    else:
        duration_s = DURATION_S
        sets = [f"duration_s={DURATION_S}", "rtf=0", *_port_overrides(scenario)]
        out = tmp_path / "run"
        command = [_skyground(), "run", name, "--out", str(out), "--no-progress"]
        for value in sets:
            command += ["--set", value]
        result = subprocess.run(command, capture_output=True, text=True, timeout=180, cwd=REPO)
        assert result.returncode == 0, result.stderr[-3000:]
    summary = read_summary(out)
    assert summary["error"] is None and summary["completed"] is True, summary["error"]
    assert summary["steps"] == round(duration_s / scenario.step_s)
    assert set(summary["participants"]) == {p.name for p in scenario.participants}
    for log in sorted((out / "logs").glob("*.log")):
        assert "Traceback" not in log.read_text(), f"{log.name}:\n{log.read_text()[-3000:]}"
