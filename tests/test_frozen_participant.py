"""A participant frozen with SIGSTOP is named as not answering, with its step, not as
having left the bus; the run ends within its timeout and leaves no process.

Real multi-process ``skyground run lift`` commands; the test freezes one runner and, at
the end, continues and kills whatever of the run would still be there.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, read_summary, skyground_processes, wait_rows

pytestmark = [pytest.mark.slow, pytest.mark.alone]  # each bounds how long the run takes to stop


def participant_pids(mark: str, name: str) -> list[int]:
    """The live processes of participant ``name`` of the run marked ``mark``."""
    wanted = {f"SKYGROUND_TEST_MARK={mark}".encode(), f"SKYGROUND_PARTICIPANT={name}".encode()}
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            environ = set((entry / "environ").read_bytes().split(b"\0")) if entry.name.isdigit() else set()
        except OSError:
            continue
        if wanted <= environ:
            pids.append(int(entry.name))
    return pids


def freeze_during_run(tmp_path: Path, monkeypatch, name: str, *sets: str) -> tuple[str, float, Path]:
    """Run lift, SIGSTOP ``name``'s runner 2 s simulated in; (stderr, s from the freeze to
    the command's end, output folder), once nothing of the run is left."""
    mark = f"frozen-{os.getpid()}-{name}-{len(sets)}"
    monkeypatch.setenv("SKYGROUND_TEST_MARK", mark)
    out = tmp_path / "run"
    command = [sys.executable, "-m", "skyground", "run", "lift", "--no-progress", "--out", str(out)]
    for assignment in sets:
        command += ["--set", assignment]
    proc = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_rows(out / "quad1.csv", 200)
        frozen = participant_pids(mark, name)
        assert len(frozen) == 1
        os.kill(frozen[0], signal.SIGSTOP)
        since = time.monotonic()
        _, stderr = proc.communicate(timeout=60)
        elapsed = time.monotonic() - since
        assert not skyground_processes(mark), "the run left a process behind"
    finally:
        for pid in skyground_processes(mark):
            os.kill(pid, signal.SIGCONT)
            os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, stderr
    return stderr, elapsed, out


@pytest.mark.parametrize("name, barrier", [("lift", "auto"), ("quad1", "tick")])
def test_frozen_participant_is_not_answering(tmp_path, monkeypatch, name, barrier):
    # one-hop (checkpoints: a stall, then a REPORT round unanswered) and the tick path
    # (no done within bus.timeout_s); both before zenoh's 10 s lease would expire
    stderr, elapsed, out = freeze_during_run(tmp_path, monkeypatch, name, "bus.timeout_s=3",
                                             f"bus.barrier={barrier}")
    summary = read_summary(out)
    step = summary["steps"]
    line = f"participant(s) {name} did not finish step {step} within 3 s: {name}'s process is stopped by SIGSTOP or Ctrl-Z"
    assert summary["error"] == line and summary["completed"] is False
    assert stderr.splitlines()[0] == f"skyground: run failed: {line}"
    assert 200 <= step < 400 and "Traceback" not in stderr
    assert elapsed < 3 + 4, elapsed  # the timeout, the stall, the stop of the children


def test_frozen_participant_whose_session_lease_expires(tmp_path, monkeypatch):
    # bus.timeout_s 10 s: zenoh's 10 s lease runs out first and the token vanishes, which
    # used to read "left the bus"
    stderr, elapsed, out = freeze_during_run(tmp_path, monkeypatch, "quad1")
    summary = read_summary(out)
    line = (f"participant 'quad1' is not answering (its process is stopped by SIGSTOP or Ctrl-Z, its bus session "
            f"timed out) at step {summary['steps']}")
    assert summary["error"] == line, summary["error"]
    assert stderr.splitlines()[0].startswith(f"skyground: run failed: {line}"), stderr
    assert elapsed < 10 + 4, elapsed
