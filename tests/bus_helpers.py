"""Helpers of the lockstep bus tests (test_bus_lockstep.py, test_bus_one_hop.py)."""

from __future__ import annotations

import json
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


def interrupted_run(scenario: str, out: Path, after_s: float, *options: str) -> dict:
    """``skyground run`` stopped by a Ctrl-C (SIGINT) after ``after_s``: its summary."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "skyground", "run", scenario, "--out", str(out), *options],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    time.sleep(after_s)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr
    summary = read_summary(out)
    assert summary["completed"] and summary["stopped_by_user"]
    return summary
