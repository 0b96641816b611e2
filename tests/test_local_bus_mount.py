"""The in-process bus when a participant cannot start: summary.json is written either way.

A participant whose ``create`` refuses its parameters is bad input (exit 2), one that
raises anything else a failed run (exit 1), as on the multi-process bus; both leave a
``summary.json`` that says so (``completed`` false, 0 steps, the error).
"""

from __future__ import annotations

import os

import pytest

from conftest import read_summary, run_cli

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

SCENARIO = """
seed = 1
step_s = 0.01
duration_s = 0.2

[[participants]]
name = "idle"
module = "bridge.noop"

[[participants]]
name = "starter"
module = "starter_module"
"""


@pytest.mark.parametrize("raised, code", [("RuntimeError('boom at create')", 1),
                                          ("ValueError('no such gain')", 2)])
def test_a_participant_that_cannot_start_leaves_a_summary(tmp_path, raised, code):
    (tmp_path / "starter_module.py").write_text(f"def create(context):\n    raise {raised}\n")
    toml = tmp_path / "start.toml"
    toml.write_text(SCENARIO)
    out = tmp_path / "run"
    result = run_cli("run", str(toml), "--no-progress", "--in-process", "--out", str(out),
                     env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert result.returncode == code, result.stderr
    summary = read_summary(out)
    assert summary["completed"] is False and summary["steps"] == 0
    assert "'starter'" in summary["error"] and raised.split("(")[1].strip("')") in summary["error"]
    last = result.stderr.strip().splitlines()
    if code == 2:  # bad input: the one line, no traceback
        assert len(last) == 1 and "cannot start with these parameters: no such gain" in last[0], result.stderr
    else:  # a failed run: the run-failed line (the traceback is logged above it, a debugging bus)
        failed = [line for line in last if line.startswith("skyground: run failed: participant 'starter'")]
        assert len(failed) == 1 and "RuntimeError('boom at create')" in failed[0], result.stderr
