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
