"""Shared helpers for skyground tests: run the real CLI, find a run's processes."""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

import skyground  # noqa: F401  the application: its bundled scenarios and command (bridge.application)

REPO = Path(__file__).resolve().parent.parent


def run_cli(*args: str, timeout: float = 120.0, **kwargs) -> subprocess.CompletedProcess:
    """Run ``python -m skyground`` (the skyground command) and capture its output.

    This checkout's code is imported also where ``cwd`` is another folder.
    """
    env = dict(kwargs.pop("env", os.environ))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (str(REPO), env.get("PYTHONPATH"))))
    return subprocess.run(
        [sys.executable, "-m", "skyground", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=kwargs.pop("cwd", REPO),
        env=env,
        **kwargs,
    )


@pytest.fixture
def cli_here(capsys, caplog):
    """``cli_here(*args)``: the skyground command's ``main(args)`` in this process, as a
    ``CompletedProcess`` (returncode, stdout, stderr).

    For checks repeated over many inputs, where starting the real command (about 1.3 s of
    imports each, several seconds on a loaded machine) would be most of the test; each such
    test keeps one case through the real command (``run_cli``). A log record at WARNING or
    above fails the call: the real command would print it on stderr.
    """
    from skyground.cli import main

    def run(*args: str) -> subprocess.CompletedProcess:
        capsys.readouterr()
        caplog.clear()
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's errors, as the real command exits
            code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
        captured = capsys.readouterr()
        loud = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
        assert not loud, f"logged on stderr by the real command: {loud}"
        return subprocess.CompletedProcess(["skyground", *args], code, captured.out, captured.err)

    return run


def call_in_fresh_interpreter(module: str, function: str, *args: str, timeout: float = 120.0) -> bytes:
    """The bytes ``module.function(*args)`` returns in a new Python process.

    The child gets another string-hash seed than this process, so output that depends on
    set iteration order, wall time, process ids or global random state differs from the
    same call made here.
    """
    code = ("import importlib, sys; sys.path.insert(0, sys.argv[1]); "
            "sys.stdout.buffer.write(getattr(importlib.import_module(sys.argv[2]), sys.argv[3])(*sys.argv[4:]))")
    seed = "2" if os.environ.get("PYTHONHASHSEED") == "1" else "1"
    result = subprocess.run(
        [sys.executable, "-c", code, str(REPO / "tests"), module, function, *args],
        capture_output=True, timeout=timeout, cwd=REPO, env={**os.environ, "PYTHONHASHSEED": seed},
    )
    assert result.returncode == 0, result.stderr.decode(errors="replace")
    return result.stdout


def read_summary(out_dir: Path) -> dict:
    return json.loads((out_dir / "summary.json").read_text())


def processes_of_run(run_id: str) -> list[int]:
    """PIDs of live processes started for run ``run_id`` (marked in their environment)."""
    marker = f"SKYGROUND_RUN_ID={run_id}".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes()
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker in environ.split(b"\0") and state != "Z":
            pids.append(int(entry.name))
    return pids


def skyground_processes(mark: str | None = None) -> list[int]:
    """PIDs of live participant processes, or of every process carrying ``mark``."""
    wanted = None if mark is None else f"SKYGROUND_TEST_MARK={mark}".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state == "Z":
            continue
        if wanted is not None and wanted in environ:
            pids.append(int(entry.name))  # anything the test started: launcher, tools, ...
        elif wanted is None and any(item.startswith(b"SKYGROUND_RUN_ID=") for item in environ):
            pids.append(int(entry.name))
    return pids


@pytest.fixture
def no_leftover_processes(monkeypatch, request):
    """Fail if the test leaves a process behind (launcher, participant, tool).

    Everything the test starts inherits a mark in its environment, so processes of other
    jobs on the machine are not counted.
    """
    mark = f"{os.getpid()}-{request.node.nodeid}"
    monkeypatch.setenv("SKYGROUND_TEST_MARK", mark)
    yield
    left = skyground_processes(mark)
    assert not left, f"participant processes left behind: {sorted(left)}"


# -- two workers (pytest-xdist; pyproject's addopts: -n 2 --dist loadgroup) ---------------
# A session fixture is made once per worker, so the tests that read one shared run (below)
# are sent to one worker as an xdist group. A test marked ``alone`` asserts wall-clock
# bounds that a neighbour's full cores would move (timeouts, pacing, stop latencies): while
# it runs, the other worker waits between two tests. Only the other worker waits: other
# jobs on the machine are not this suite's to stop.

SHARED_RUN_GROUPS = {
    "lift_in_process_run": "lift-runs",
    "bundled_bus_run": "lift-runs",
    "lift_bus_run": "lift-runs",
    "optical_tracking_run": "optical-tracking-run",
    "coalition_relays_short_runs": "coalition-relays-runs",
    "relay_single_bus_run": "relay-single-bus-run",
    "optical_tracking_bus_run": "optical-tracking-run",  # judged against optical_tracking_run
    "lift_fmu_bus_run": "lift-runs",  # judged against lift_bus_run
    "dask_cluster": "dask-cluster",
}


# The same holds for a module-scoped run of one test module: --dist loadgroup hands every
# ungrouped test to whichever worker is free, so the tests reading one module's run can be
# split over both workers, each of which then makes the run (xdist's scheduler replayed on
# this collection did so for relay-single's whole in-process run, 50 s on one worker).
# (test module, fixture) of the module runs that cost seconds:
MODULE_RUNS = {
    ("test_battery_flight.py", "flight"),
    ("test_coalition_mission.py", "staffed_run"),
    ("test_datamule_deliver.py", "run"),
    ("test_datamule_mule_run.py", "run"),
    ("test_figures.py", "short_lifts"),
    ("test_full_mission.py", "full_mission"),
    ("test_lift_closed_loop.py", "exp1"),
    ("test_relays_single.py", "in_process"),
    ("test_relays_team.py", "cooperative"),
    ("test_trials.py", "sweep"),
}


def pytest_collection_modifyitems(config, items):
    """The xdist group of each test that reads a shared run, by the fixtures it asks for:
    a run shared by several modules (SHARED_RUN_GROUPS) first, else its module's run.

    A test that asks for one with ``request.getfixturevalue`` marks its group itself.
    """
    for item in items:
        groups = sorted({SHARED_RUN_GROUPS[name] for name in item.fixturenames if name in SHARED_RUN_GROUPS})
        groups = groups or sorted(f"{item.path.stem}-{name}" for name in item.fixturenames
                                  if (item.path.name, name) in MODULE_RUNS)
        if groups and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(groups[0]))


@contextlib.contextmanager
def _turn(config, alone: bool):
    """Hold this worker's turn: shared with the other worker, or the whole turn if ``alone``.

    Two ``flock`` files per test run: a gate taken briefly to enter, so that a test waiting
    to run alone keeps newcomers out while the running ones finish, and the turn itself.
    """
    folder = Path(tempfile.gettempdir()) / f"skyground-tests-{config.workerinput['testrunuid']}"
    folder.mkdir(exist_ok=True)
    with open(folder / "gate", "a") as gate, open(folder / "turn", "a") as turn:
        fcntl.flock(gate, fcntl.LOCK_EX)
        try:
            fcntl.flock(turn, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
        finally:
            fcntl.flock(gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(turn, fcntl.LOCK_UN)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Under pytest-xdist, a test marked ``alone`` runs (setup, call, teardown) alone."""
    if not hasattr(item.config, "workerinput"):
        yield
        return
    with _turn(item.config, item.get_closest_marker("alone") is not None):
        yield


# -- runs shared by several test modules --------------------------------------------------
# Runs are deterministic (lockstep, fixed seed), so one run can serve every module that
# asserts on the same scenario with the same options; each costs tens of seconds. Tests
# read these folders and must not write into them. Each run is marked like
# no_leftover_processes marks a test's, and fails if it leaves a process behind.

def shared_run(folder: Path, *args: str, timeout: float) -> tuple[Path, subprocess.CompletedProcess]:
    """``skyground run <args> --no-progress --out <folder>``, checked: (folder, result)."""
    mark = f"{os.getpid()}-shared-{folder}"
    result = run_cli("run", *args, "--no-progress", "--out", str(folder), timeout=timeout,
                     env={**os.environ, "SKYGROUND_TEST_MARK": mark})
    assert result.returncode == 0, result.stderr
    left = skyground_processes(mark)
    assert not left, f"participant processes left behind by run {args}: {sorted(left)}"
    return folder, result


@pytest.fixture(scope="session")
def lift_in_process_run(tmp_path_factory):
    """``skyground run lift --in-process`` at full length (21 s, lab realism): (folder, result)."""
    return shared_run(tmp_path_factory.mktemp("lift-in-process") / "run", "lift", "--in-process", timeout=240.0)


@pytest.fixture(scope="session")
def bundled_bus_run(tmp_path_factory):
    """``bundled_bus_run(name)``: ``skyground run <name>`` on the multi-process zenoh bus at
    full length, run once per session: (folder, result)."""
    runs = {}

    def run(name: str):
        if name not in runs:
            runs[name] = shared_run(tmp_path_factory.mktemp(f"{name}-bus") / "run", name, timeout=240.0)
        return runs[name]

    return run


@pytest.fixture(scope="session")
def lift_bus_run(bundled_bus_run):
    """``skyground run lift`` on the multi-process zenoh bus at full length: (folder, result)."""
    return bundled_bus_run("lift")


@pytest.fixture(scope="session")
def optical_tracking_run(tmp_path_factory):
    """``skyground run optical-tracking --in-process`` at full length: the run's folder."""
    return shared_run(tmp_path_factory.mktemp("optical-tracking") / "run", "optical-tracking", "--in-process",
                      timeout=300.0)[0]


COALITION_SHORT_S = "3"


@pytest.fixture(scope="session")
def coalition_relays_short_runs(tmp_path_factory):
    """``skyground run coalition-relays --duration 3`` on each bus: {"bus": folder, "local": folder}."""
    root = tmp_path_factory.mktemp("coalition-relays-short")
    return {bus: shared_run(root / bus, "coalition-relays", "--duration", COALITION_SHORT_S, *extra, timeout=240.0)[0]
            for bus, extra in (("bus", ()), ("local", ("--in-process",)))}


# The first seconds of a bundled scenario on the multi-process bus, judged against its
# in-process run or a longer bus run by its own module and, as the bundled scenario's smoke
# run, by test_bundled_scenarios.py: {scenario: simulated seconds}. relay-single's 10 s are
# past the relay's climb (~2.5 s), with every sensor's reports reaching the base.
BUS_RUNS_SHORT_S = {"relay-single": "10", "optical-tracking": "3", "lift-fmu": "4"}


def _short_bus_run(tmp_path_factory, name: str) -> Path:
    """``skyground run <name> --duration BUS_RUNS_SHORT_S[name]`` on the multi-process bus."""
    folder = tmp_path_factory.mktemp(f"{name}-bus-short") / "run"
    return shared_run(folder, name, "--duration", BUS_RUNS_SHORT_S[name], timeout=600.0)[0]


@pytest.fixture(scope="session")
def relay_single_bus_run(tmp_path_factory):
    """``skyground run relay-single --duration 10`` on the multi-process bus: the run's folder."""
    return _short_bus_run(tmp_path_factory, "relay-single")


@pytest.fixture(scope="session")
def optical_tracking_bus_run(tmp_path_factory):
    """``skyground run optical-tracking --duration 3`` on the multi-process bus: the run's folder."""
    return _short_bus_run(tmp_path_factory, "optical-tracking")


@pytest.fixture(scope="session")
def lift_fmu_bus_run(tmp_path_factory):
    """``skyground run lift-fmu --duration 4`` on the multi-process bus: the run's folder."""
    return _short_bus_run(tmp_path_factory, "lift-fmu")


def wait_rows(path: Path, rows: int, timeout_s: float = 60.0) -> None:
    """Wait until the CSV at ``path`` has ``rows`` lines (the run is stepping)."""
    deadline = time.monotonic() + timeout_s
    while not (path.exists() and path.read_text().count("\n") >= rows):
        assert time.monotonic() < deadline, f"{path} never reached {rows} rows"
        time.sleep(0.05)


def signalled_lift_run(out: Path, rows: int, signals: tuple[int, ...], gap_s: float = 0.0,
                       *extra: str) -> subprocess.CompletedProcess:
    """``skyground run lift --out out *extra``; once quad1.csv has ``rows`` lines (the run
    is stepping), ``signals`` sent ``gap_s`` apart; its exit code and output."""
    command = [sys.executable, "-m", "skyground", "run", "lift", "--no-progress", "--out", str(out), *extra]
    proc = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_rows(out / "quad1.csv", rows)
        for i, sig in enumerate(signals):
            time.sleep(gap_s if i else 0)
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(command, proc.returncode, stdout, stderr)
