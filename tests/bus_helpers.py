"""Helpers of the lockstep bus tests (test_bus_lockstep.py, test_bus_one_hop.py, test_time_base.py)."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import REPO, read_summary, run_cli


def outputs(folder: Path, with_summary: bool = True) -> dict[str, bytes]:
    """Every output file of a run by relative path (``logs/`` is not output)."""
    return {
        str(path.relative_to(folder)): path.read_bytes()
        for path in sorted(folder.rglob("*"))
        if path.is_file() and path.relative_to(folder).parts[0] != "logs"
        and (with_summary or path.name != "summary.json")
    }


def deterministic(summary: dict | bytes) -> dict:
    """``summary.json`` (parsed or not) without the keys it lists as nondeterministic."""
    if isinstance(summary, bytes):
        summary = json.loads(summary)
    return {k: v for k, v in summary.items() if k not in summary["nondeterministic_keys"]}


def assert_lockstep(summary: dict) -> None:
    """pingpong participants: every message arrived once, in order, the step after it was
    sent (at least one a step each), and everyone saw the same sequence."""
    participants = summary["participants"]
    sent = {name: p["sent"] for name, p in participants.items()}
    assert all(n >= summary["steps"] for n in sent.values())
    for name, p in participants.items():
        assert p["received"] == sent, f"{name} lost or duplicated messages"
        assert p["late"] == 0 and p["out_of_order"] == 0
    assert len({p["digest"] for p in participants.values()}) == 1, "participants saw different sequences"


def failing_run(scenario: str, out: Path, *sets: str) -> tuple[subprocess.CompletedProcess, dict]:
    """``skyground run`` with ``--set`` assignments that make it fail: its result and summary."""
    args = [arg for assignment in sets for arg in ("--set", assignment)]
    result = run_cli("run", scenario, "--out", str(out), "--no-progress", *args)
    assert result.returncode == 1, result.stderr
    return result, read_summary(out)


def run_on_a_terminal(scenario: str, out: Path, *options: str, stop_at_sim_s: float | None = None,
                      timeout_s: float = 90.0, env: dict | None = None) -> tuple[int, str, str]:
    """``skyground run`` with standard error on a pseudo-terminal, so it draws its progress
    bar: (exit code, what the terminal showed, standard output).

    With ``stop_at_sim_s`` a Ctrl-C (SIGINT) goes when the bar shows that much sim time
    (however long start-up took on a loaded host), and the test fails by name if the run
    ends or ``timeout_s`` passes before; without it the run goes to its end in ``timeout_s``.
    """
    controller, terminal = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "skyground", "run", scenario, "--out", str(out), *options],
        cwd=REPO, stdout=subprocess.PIPE, stderr=terminal, text=True, env=env,
    )
    os.close(terminal)
    shown, deadline = "", time.monotonic() + timeout_s
    try:
        while stop_at_sim_s is None or _bar_sim_s(shown) < stop_at_sim_s:
            ended = proc.poll() is not None
            assert stop_at_sim_s is None or not ended, \
                f"the run ended before {stop_at_sim_s} s of sim time: {shown[-300:]}"
            assert time.monotonic() < deadline, f"the run did not get there in {timeout_s} s: {shown[-300:]}"
            if select.select([controller], [], [], 0.5 if stop_at_sim_s else 0.2)[0]:
                try:
                    chunk = os.read(controller, 4096).decode(errors="replace")
                except OSError:  # the run closed the terminal: all it showed is read
                    chunk = ""
                shown += chunk
                if not chunk and ended:
                    break
            elif ended:
                break
        if stop_at_sim_s is not None:
            proc.send_signal(signal.SIGINT)
        stdout = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(controller)
    return proc.returncode, shown, stdout


def interrupted_run(scenario: str, out: Path, after_sim_s: float, *options: str, timeout_s: float = 90.0) -> dict:
    """``skyground run`` stopped by a Ctrl-C (SIGINT) once its progress bar shows
    ``after_sim_s`` of sim time (:func:`run_on_a_terminal`): its summary."""
    code, shown, _ = run_on_a_terminal(scenario, out, *options, stop_at_sim_s=after_sim_s, timeout_s=timeout_s)
    assert code == 0, shown[-2000:]
    summary = read_summary(out)
    assert summary["completed"] and summary["stopped_by_user"]
    return summary


def _bar_sim_s(shown: str) -> float:
    """The latest sim time the progress bar drew (``sim 1.23 ...``), -1 before the first."""
    found = re.findall(r"sim\s+([0-9.]+)", shown)
    return float(found[-1]) if found else -1.0
