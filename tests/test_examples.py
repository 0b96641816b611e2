"""examples/ as a user runs them: each copied into a fresh folder and run from there.

No ``PYTHONPATH`` and the copy's folder as working directory, so each example imports the
installed skyground (CI installs the checkout with ``pip install '.[test]'``), as it would
after the README's install. The pytest example runs twice: the same tests pass and their
run folders hold the same bytes.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bus_helpers import deterministic, outputs
from conftest import REPO, read_summary

EXAMPLES = REPO / "examples"


def _as_user(tmp_path: Path, *names: str) -> Path:
    """A fresh folder with copies of the examples ``names``."""
    folder = tmp_path / "user"
    folder.mkdir(exist_ok=True)
    for name in names:
        source = EXAMPLES / name
        if source.is_dir():
            shutil.copytree(source, folder / name)
        else:
            shutil.copy(source, folder / name)
    return folder


def _run(folder: Path, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """``python *args`` in ``folder`` against the installed package (no PYTHONPATH)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    result = subprocess.run([sys.executable, *args], cwd=folder, env=env, capture_output=True, text=True,
                            timeout=timeout)
    assert result.returncode == 0, f"{args}: exit {result.returncode}\n{result.stdout}\n{result.stderr}"
    return result


@pytest.mark.slow
def test_own_participant_from_its_own_folder(tmp_path):
    folder = _as_user(tmp_path, "my_participant")
    _run(folder, "-m", "skyground", "run", "my_participant/my.toml", "--in-process", "--out", "run",
         "--no-progress")
    summary = read_summary(folder / "run")
    assert summary["completed"], summary["error"]
    alarm = summary["participants"]["alarm"]
    assert 1.45 < alarm["max_altitude_m"] < 1.55  # the takeoff's 1.5 m, seen by the user's module
    assert 0 < alarm["t_alarm_s"] < alarm["t_max_s"]


@pytest.mark.slow
def test_pytest_example_passes_and_is_deterministic(tmp_path):
    folder = _as_user(tmp_path, "test_lockstep.py")
    runs = []
    for attempt in ("first", "second"):
        result = _run(folder, "-m", "pytest", "test_lockstep.py", "-p", "no:cacheprovider", "-s", "-q",
                      f"--basetemp={tmp_path / attempt}", timeout=180)
        assert re.search(r"\b2 passed\b", result.stdout), result.stdout
        printed = [line for line in result.stdout.splitlines() if line.lstrip(".").startswith(("lift", "relay"))]
        runs.append((printed, sorted((tmp_path / attempt).glob("*0/*/summary.json"))))  # not pytest's *current links
    (first_lines, first_runs), (second_lines, second_runs) = runs
    assert len(first_lines) == 2 and first_lines == second_lines
    assert sorted(read_summary(p.parent)["scenario"] for p in first_runs) == ["lift", "relay-single"]
    for first, second in zip(first_runs, second_runs, strict=True):
        assert outputs(first.parent, with_summary=False) == outputs(second.parent, with_summary=False)
        assert deterministic(read_summary(first.parent)) == deterministic(read_summary(second.parent))


@pytest.mark.slow
def test_mavlink_script_flies_and_lands_the_same_way_twice(tmp_path):
    folder = _as_user(tmp_path, "mavlink_lockstep.py", "mavlink_lockstep.toml")
    first = _run(folder, "mavlink_lockstep.py", "--out", "run").stdout.splitlines()
    lines = first[:-1]  # the last line names the run folder
    assert "arm: ACCEPTED after 1 send(s)" in lines and "set_mode AUTO_LOITER: ACCEPTED" in lines
    climbed = next(line for line in lines if "within 5 cm of 1.5 m" in line)
    assert "armed True" in climbed
    assert re.search(r"landed, disarmed +z = +0\.0\d\d m +armed False", "\n".join(lines)), first
    summary = read_summary(folder / "run")
    assert summary["completed"] and summary["stopped_by_user"]  # closed by the script, before 30 s
    assert summary["participants"]["api"]["messages_published"] > 0  # the script's frames went out
    assert summary["steps"] < 3000
    second = _run(folder, "mavlink_lockstep.py", "--out", "again").stdout.splitlines()
    assert second[:-1] == lines  # lockstep: the same times, altitudes and message counts


@pytest.mark.slow
def test_stepping_script_plots_the_relays(tmp_path):
    folder = _as_user(tmp_path, "step_relays.py")
    result = _run(folder, "step_relays.py", "--until", "2", "--out", "run", "--figure", "relays.png")
    assert result.stdout.startswith("199 steps to 2 s"), result.stdout
    figure = (folder / "relays.png").read_bytes()
    assert figure.startswith(b"\x89PNG") and len(figure) > 20_000
    assert read_summary(folder / "run")["steps"] == 200
