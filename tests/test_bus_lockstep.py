"""The lockstep contract with real processes and a real zenoh bus (no mocks).

Delivery and order across >= 4 processes over >= 1000 steps, byte-identical outputs under
CPU load, and a crashed or hung participant ending the run with a named error.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bus_helpers import assert_lockstep, deterministic, failing_run, interrupted_run, outputs
from conftest import REPO, processes_of_run, read_summary, run_cli

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]


def test_every_message_arrives_once_in_order_next_step(tmp_path):
    out = tmp_path / "run"
    result = run_cli("run", "pingpong", "--out", str(out), "--duration", "12", "--no-progress")
    assert result.returncode == 0, result.stderr
    summary = read_summary(out)
    assert summary["steps"] == 1200 and summary["completed"] is True
    assert len(summary["participants"]) >= 4
    assert_lockstep(summary)


def test_bus_floor_pair_burns_the_work_it_is_given_and_keeps_the_contract(tmp_path):
    """The bundled pair behind docs/lift.md's bus-floor figures: work_us really costs time."""
    out = tmp_path / "run"
    result = run_cli("run", "bus-floor-pair", "--out", str(out), "--duration", "0.3", "--no-progress",
                     "--set", "alpha.work_us=2000", "--set", "bravo.work_us=2000")
    assert result.returncode == 0, result.stderr
    summary = read_summary(out)
    assert summary["completed"] is True and summary["steps"] == 30
    # 2 ms of busy work in a 10 ms step: at most 5x, whatever the bus costs (with no work
    # the pair runs at ~40x on the project's 2-core VM)
    assert 0 < summary["rtf"] <= 5.0
    alpha, bravo = summary["participants"]["alpha"], summary["participants"]["bravo"]
    assert alpha["received"]["bravo"] == bravo["sent"] and bravo["received"]["alpha"] == alpha["sent"]
    assert alpha["late"] == bravo["late"] == 0 and alpha["out_of_order"] == bravo["out_of_order"] == 0
    # summary.json's cpu: the runner's thread-CPU measure of each participant's step sees
    # the 2 ms busy loop (less only if the host preempts the loop), and nothing deferred
    for name in ("alpha", "bravo"):
        cpu = summary["cpu"][name]
        assert cpu["steps"] == 30 and 1000 <= cpu["step_us"] <= 10_000 and cpu["deferred_us"] < 1000, cpu
        # its process's CPU holds the busy steps and zenoh's threads; its own peak memory
        assert cpu["process_cpu_s"] >= 30 * cpu["step_us"] * 1e-6, cpu
        assert 10 < cpu["max_rss_mb"] < 1000, cpu
    assert "cpu" in summary["nondeterministic_keys"]


def test_same_seed_same_bytes_under_cpu_load(tmp_path):
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        runs = []
        for index, extra in enumerate(([], [], ["--seed", "2"])):
            out = tmp_path / f"run{index}"
            result = run_cli(
                "run", "pingpong", "--out", str(out), "--duration", "5", "--no-progress",
                "--set", "charlie.work_us=300", *extra,
            )
            assert result.returncode == 0, result.stderr
            runs.append(outputs(out))
    finally:
        burner.kill()
        burner.wait()
    first, second, other_seed = runs
    assert first.keys() == second.keys()
    for name in first:
        if name == "summary.json":
            assert deterministic(first[name]) == deterministic(second[name])
            # and the deterministic part is byte-for-byte the same text
            varying = ("wall_time_s", "startup_s", "rtf", "barrier", "ticks_sent", "grants_sent", "mode",
                       "step_us", "deferred_us",  # these two: "cpu", measured CPU per step
                       "process_cpu_s", "max_rss_mb",  # and the process's CPU and peak memory
                       "git_commit")  # "software": another session may commit between the runs
            strip = lambda b: b"\n".join(l for l in b.splitlines() if not any(
                f'"{k}":' in l.decode() for k in varying))
            assert strip(first[name]) == strip(second[name])
        else:
            assert first[name] == second[name], f"{name} differs between identical runs"
    assert deterministic(other_seed["summary.json"]) != deterministic(first["summary.json"]), (
        "a different seed should change the run")


def test_sigkilled_participant_ends_run_with_named_error(tmp_path):
    started = time.monotonic()
    result, summary = failing_run("pingpong", tmp_path / "run", "duration_s=30", "bravo.kill_self_at_step=250",
                                  "bus.timeout_s=5")
    elapsed = time.monotonic() - started
    assert "participant 'bravo' was killed by SIGKILL at step 250" in result.stderr
    assert elapsed < 5 + 15  # timeout plus start-up and shutdown, far below the 30 s run
    assert summary["completed"] is False and "bravo" in summary["error"]
    assert summary["steps"] == 250


def test_hung_participant_ends_run_within_timeout(tmp_path):
    result, summary = failing_run("pingpong", tmp_path / "run", "duration_s=60", "delta.hang_at_step=100",
                                  "bus.timeout_s=2")
    assert "delta" in result.stderr and "did not finish step 100 within 2 s" in result.stderr
    assert summary["steps"] == 100 and summary["completed"] is False


def test_externally_killed_participant_leaves_no_process(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "skyground", "run", "pingpong", "--out", str(out),
         "--duration", "120", "--rtf", "1", "--no-progress"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        victim = None
        deadline = time.monotonic() + 30
        while victim is None and time.monotonic() < deadline:
            for pid in _children_of(proc.pid):
                if b"SKYGROUND_PARTICIPANT=charlie" in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0"):
                    victim = pid
            time.sleep(0.2)
        assert victim is not None, "participant charlie never started"
        time.sleep(1.0)
        run_id = _run_id_of(victim)
        os.kill(victim, signal.SIGKILL)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1
    assert "charlie" in stderr
    assert processes_of_run(run_id) == []
    assert read_summary(out)["completed"] is False


def _children_of(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _run_id_of(pid: int) -> str:
    for item in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0"):
        if item.startswith(b"SKYGROUND_RUN_ID="):
            return item.split(b"=", 1)[1].decode()
    raise AssertionError("no run id")


def test_missing_participant_fails_the_join_barrier(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        'duration_s = 1.0\n[bus]\njoin_timeout_s = 3.0\n'
        '[[participants]]\nname = "here"\nmodule = "mission.pingpong"\n'
        '[[participants]]\nname = "away"\nmodule = "mission.pingpong"\nexternal = true\n'
    )
    result = run_cli("run", str(scenario), "--out", str(tmp_path / "out"), "--no-progress")
    assert result.returncode == 1
    assert "away did not join within 3 s" in result.stderr
    assert read_summary(tmp_path / "out")["steps"] == 0


def test_ctrl_c_stops_an_unbounded_run_cleanly(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        "duration_s = inf\n"
        + "".join(f'[[participants]]\nname = "p{i}"\nmodule = "mission.pingpong"\n' for i in range(2))
    )
    summary = interrupted_run(str(scenario), tmp_path / "out", 1.0, "--rtf", "1")
    assert summary["steps"] > 50
    for p in summary["participants"].values():
        assert p["late"] == 0 and p["received_total"] > 0


@pytest.mark.alone
def test_real_time_pacing(tmp_path):
    out = tmp_path / "run"
    started = time.monotonic()
    result = run_cli("run", "pingpong", "--out", str(out), "--duration", "2", "--rtf", "1", "--no-progress")
    assert result.returncode == 0, result.stderr
    summary = read_summary(out)
    assert time.monotonic() - started >= 2.0
    assert 0.9 <= summary["rtf"] <= 1.02
