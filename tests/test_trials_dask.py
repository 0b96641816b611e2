"""``skyground trials --dask``: a sweep on a Dask cluster is the sweep local jobs make.

The cluster is a real ``distributed.LocalCluster`` of two worker processes (one thread
each) on loopback, in a process of its own started in another folder than the sweep's
command, with free ports chosen by the system.
"""

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridge.trials import TrialsError
from conftest import REPO, run_cli
from test_trials import FLAKY, SCENARIO

CLUSTER = """
import sys
from distributed import LocalCluster

cluster = LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                       scheduler_port=0, dashboard_address=None)
print(cluster.scheduler_address, flush=True)
sys.stdin.read()  # until the test closes the pipe
cluster.close()
"""

AGGREGATE_FILES = ("sweep.json", "aggregate.json", "aggregate.csv", "distributions.png", "timeseries/flaky.csv")


def failure_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if " failed: " in line]


def processes_naming(text: str) -> list[int]:
    """The live processes whose command line contains ``text``."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if text.encode() in cmdline.read_bytes():
                found.append(int(cmdline.parent.name))
        except OSError:
            continue
    return found


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """The flaky scenario beside its participant, and the address of a 2-worker LocalCluster
    whose workers fail seed 2 and count the trials they run."""
    root = tmp_path_factory.mktemp("dask")
    (root / "flaky.py").write_text(FLAKY)
    (root / "flaky.toml").write_text(SCENARIO)
    elsewhere = root / "cluster"  # the workers' working folder is not the sweep command's
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(REPO), "FLAKY_FAIL_SEEDS": "2", "FLAKY_COUNTER": str(root / "count")}
    proc = subprocess.Popen([sys.executable, "-c", CLUSTER], cwd=elsewhere, env=env, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), address
        yield root, address
    finally:
        proc.stdin.close()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


@pytest.fixture(scope="module")
def sweeps(dask_cluster):
    """Seeds 0-3 (seed 2 failing) with --jobs 2 and with --dask, from the scenario's folder
    with relative paths."""
    root, address = dask_cluster
    args = ["trials", "flaky.toml", "--seeds", "0-3", "--in-process"]
    env = {**os.environ, "FLAKY_FAIL_SEEDS": "2", "FLAKY_COUNTER": str(root / "count-local")}
    local = run_cli(*args, "--jobs", "2", "--out", "local", cwd=root, env=env, timeout=120)
    dask = run_cli(*args, "--dask", address, "--out", "dask", cwd=root, timeout=120)
    return root, address, local, dask


@pytest.mark.slow
def test_a_dask_sweep_gives_the_aggregate_bytes_of_local_jobs(sweeps):
    root, _address, local, dask = sweeps
    assert local.returncode == 1, local.stderr
    assert dask.returncode == 1, dask.stderr
    for name in AGGREGATE_FILES:
        assert (root / "dask" / name).read_bytes() == (root / "local" / name).read_bytes(), name
    assert json.loads((root / "dask" / "aggregate.json").read_text())["seeds"] == [0, 1, 3]
    assert sorted((root / "count").read_text().split()) == ["0", "1", "2", "3"]  # the workers ran them


@pytest.mark.slow
def test_a_failing_seed_on_dask_is_reported_as_with_local_jobs(sweeps):
    root, _address, local, dask = sweeps
    assert failure_lines(dask.stderr) == failure_lines(local.stderr)
    assert len(failure_lines(dask.stderr)) == 1 and "seed 2 failed" in dask.stderr
    assert "fails on purpose" in dask.stderr
    assert "fails on purpose" in (root / "dask" / "seed-2" / "trial.log").read_text()
    assert not list((root / "dask").glob(".seed-*.log"))  # every trial's output moved into its folder


@pytest.mark.slow
def test_resume_over_dask_runs_only_the_unfinished_seeds(sweeps):
    root, address, _local, _dask = sweeps
    out = root / "resumed"
    shutil.copytree(root / "dask", out)
    shutil.rmtree(out / "seed-3")  # as if the sweep was stopped before seed 3 ran
    before = (root / "count").read_text().split()
    result = run_cli("trials", "flaky.toml", "--seeds", "0-3", "--in-process", "--dask", address, "--out", "resumed",
                     "--resume", cwd=root, timeout=120)
    assert result.returncode == 1, result.stderr  # seed 2 still fails on the workers
    assert sorted((root / "count").read_text().split()[len(before):]) == ["2", "3"]
    for name in AGGREGATE_FILES:
        assert (out / name).read_bytes() == (root / "dask" / name).read_bytes(), name


@pytest.mark.slow
def test_a_hung_trial_on_dask_times_out_by_seed_and_is_stopped(dask_cluster, tmp_path):
    _root, address = dask_cluster
    out = tmp_path / "hung"
    result = run_cli("trials", "pingpong", "--seeds", "0-1", "--in-process", "--set", "duration_s=0.2",
                     "--set", "alpha.hang_at_step=2", "--timeout", "2", "--dask", address, "--out", str(out),
                     timeout=60)
    assert result.returncode == 1, result.stderr
    failed = json.loads((out / "aggregate.json").read_text())["failed"]
    assert [f["seed"] for f in failed] == [0, 1]
    assert all(f["error"] == "timed out after 2 s" for f in failed)
    assert processes_naming(str(out)) == []  # the workers stopped their trials


@pytest.mark.slow
def test_trials_on_dask_stop_when_the_sweep_command_is_killed(dask_cluster, tmp_path):
    _root, address = dask_cluster
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "skyground", "trials", "pingpong", "--seeds", "0-1", "--in-process",
                             "--set", "duration_s=60", "--set", "rtf=1", "--dask", address, "--out", str(out)],
                            cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while len(processes_naming(f"{out}/seed-")) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(processes_naming(f"{out}/seed-")) == 2  # both trials run on the workers
    finally:
        proc.kill()  # SIGKILL: the command cannot stop its trials itself
        proc.wait(10)
    deadline = time.monotonic() + 10  # CLIENT_CHECK_S, then the SIGINT stop of an in-process run
    while processes_naming(f"{out}/seed-") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert processes_naming(f"{out}/seed-") == []


@pytest.mark.slow  # the connect timeout's 1 s and the import of distributed
def test_a_scheduler_that_does_not_answer_is_one_line_within_the_connect_timeout():
    from bridge.trials_dask import connect

    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    started = time.monotonic()
    with pytest.raises(TrialsError, match=f"--dask {address}: no scheduler reached within 1 s") as caught:
        connect(address, timeout_s=1.0)
    assert time.monotonic() - started < 5.0
    assert "\n" not in str(caught.value)


def test_dask_without_the_extra_says_how_to_install_it(cli_here, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed: import fails
    result = cli_here("trials", "pingpong", "--seeds", "0-1", "--in-process", "--dask", "tcp://127.0.0.1:8786",
                      "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.strip() == "skyground trials: --dask needs dask.distributed: pip install 'skyground[dask]'"
    assert not (tmp_path / "out").exists()
