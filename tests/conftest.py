"""Shared helpers for skyground tests: run the real CLI, find a run's processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def run_cli(*args: str, timeout: float = 120.0, **kwargs) -> subprocess.CompletedProcess:
    """Run ``python -m bridge`` (the skyground command) and capture its output."""
    return subprocess.run(
        [sys.executable, "-m", "bridge", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=kwargs.pop("cwd", REPO),
        **kwargs,
    )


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
