"""One time base: every ``*_s`` of a run's summary is sim time (or a difference of sim times)
that its CSVs bear out, and a run shows one real-time factor.

The lift run is the session's shared ``skyground run lift --in-process`` (conftest.py);
every ``*_s`` leaf of its summary.json must have a check here, so a new time key cannot
slip in on another time base unnoticed.
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import pytest

from bridge import scenario as scenarios
from bridge.launcher import ProgressBar, ProgressLines
from bus_helpers import run_on_a_terminal
from conftest import read_summary, skyground_processes
from mission.lift.client import Phase
from mission.lift.metrics import LIFT_BAND_M, LIFT_HOLD_S
from mission.lift.modes import LiftMode
from mission.lift.params import load_params
from vehicles.load import LoadMode

EXACT = 1e-9  # both sides are the same integer µs of the bus, written as s
# keys whose "_s" is a unit other than s: the cable impulse in N s
NOT_TIMES = {"cable_impulse_n_s"}


def _rows(path: Path) -> list[dict[str, float]]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _leaves(node, path=()):
    """(path, value) of every leaf of a JSON tree; a path holds keys and list indices."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _leaves(value, (*path, i))
    else:
        yield path, node


def _time_keys(summary: dict) -> dict[str, float | None]:
    """Every leaf of the summary named ``*_s``, or inside a list or table named so
    (``first_s.raise``), but the machine's own (wall) figures, by dotted path."""
    wall = set(summary["nondeterministic_keys"])
    out = {}
    for path, value in _leaves(summary):
        names = [p for p in path[-2:] if isinstance(p, str)]
        if path[0] in wall or not any(n.endswith("_s") and n not in NOT_TIMES for n in names):
            continue
        out[".".join(str(p) for p in path)] = value
    return out


@pytest.mark.slow
def test_every_time_in_the_lift_summary_is_sim_time_as_the_csvs_say(lift_in_process_run):
    folder, _ = lift_in_process_run
    summary = read_summary(folder)
    lift_rows, quad_rows = _rows(folder / "lift.csv"), _rows(folder / "quad1.csv")
    lift = summary["participants"]["lift"]
    vehicle = summary["participants"]["quad1"]["vehicles"]["quad1"]
    step_s = summary["step_s"]
    checked = set()

    def check(key: str, value: float | None, expected: float | None) -> None:
        assert value == pytest.approx(expected, abs=EXACT), key
        checked.add(key)

    # the bus: steps of step_s, lift.csv one row a step, quad1.csv one row a step ending at sim_time_s
    check("step_s", summary["step_s"], lift_rows[1]["t_s"] - lift_rows[0]["t_s"])
    check("sim_time_s", summary["sim_time_s"], quad_rows[-1]["t_s"])

    # lift.csv: t_s is sim time, t_after_start_s the same minus the manoeuvre's start
    start = lift["maneuver_start_s"]
    (start_row,) = [r for r in lift_rows if r["t_after_start_s"] == 0.0]
    check("participants.lift.maneuver_start_s", start, start_row["t_s"])
    assert all(r["t_s"] - r["t_after_start_s"] == pytest.approx(start, abs=EXACT) for r in lift_rows)
    maneuver = [r for r in lift_rows if r["phase"] == Phase.LIFT]
    assert maneuver[0]["t_s"] == start

    # the mode switches: the first row in Pull and in Raise
    for mode, name in ((LiftMode.PULL, "pull"), (LiftMode.RAISE, "raise")):
        first = next(r for r in maneuver if r["mode"] == mode)
        check(f"participants.lift.t_{name}_s", lift[f"t_{name}_s"], first["t_s"])
        check(f"participants.lift.{name}_after_start_s", lift[f"{name}_after_start_s"], first["t_after_start_s"])

    # lifted: the first row of the final stretch with the load within 5 cm of its goal
    experiment = load_params().experiments[lift["experiment"]]
    goal_z = experiment.r_l0[2] + experiment.height
    outside = [i for i, r in enumerate(maneuver) if abs(r["load_z_m"] - goal_z) >= LIFT_BAND_M]
    lifted = maneuver[outside[-1] + 1 if outside else 0]
    assert lift["lifted"] and maneuver[-1]["t_s"] - lifted["t_s"] >= LIFT_HOLD_S - EXACT
    check("participants.lift.t_lifted_s", lift["t_lifted_s"], lifted["t_s"])
    check("participants.lift.lifted_after_start_s", lift["lifted_after_start_s"], lifted["t_after_start_s"])
    check("participants.lift.maneuver_duration_s", lift["maneuver_duration_s"], maneuver[-1]["t_s"] - start)

    # the vehicle: armed time counts quad1.csv's armed steps; the load's mode changes are its rows
    check("participants.quad1.vehicles.quad1.armed_time_s", vehicle["armed_time_s"],
          sum(r["armed"] for r in quad_rows) * step_s)
    changes = [(b["t_s"], LoadMode(int(b["load_mode"])).name)
               for a, b in zip(quad_rows, quad_rows[1:]) if a["load_mode"] != b["load_mode"]]
    transitions = vehicle["load_transitions"]
    assert transitions["count"] == len(changes)
    for i, (change, (t_s, to)) in enumerate(zip(transitions["changes"], changes)):
        assert change["to"] == to
        check(f"participants.quad1.vehicles.quad1.load_transitions.changes.{i}.t_s", change["t_s"], t_s)
    for mode, t_s in transitions["first_s"].items():
        first = next(t for t, to in changes if to == mode.upper())
        check(f"participants.quad1.vehicles.quad1.load_transitions.first_s.{mode}", t_s, first)

    # the manoeuvre's own order on the one time base: start, Pull, the load leaves the ground, lifted
    assert start < lift["t_pull_s"] < transitions["first_s"]["raise"] < lift["t_lifted_s"] < summary["sim_time_s"]
    assert set(_time_keys(summary)) == checked, "a *_s key of summary.json without a check here"


@pytest.mark.slow
@pytest.mark.parametrize("bus", ["multi-process", "in-process"])
def test_the_progress_bar_and_the_result_line_show_the_summarys_rtf(tmp_path, bus):
    out, mark = tmp_path / "run", f"{os.getpid()}-time-base-{bus}"
    code, shown, stdout = run_on_a_terminal("pingpong", out, "--duration", "1",
                                            *(("--in-process",) if bus == "in-process" else ()),
                                            timeout_s=120.0, env={**os.environ, "SKYGROUND_TEST_MARK": mark})
    assert code == 0, shown[-2000:]
    assert not skyground_processes(mark)
    rtf = read_summary(out)["rtf"]
    bar = re.findall(r"rtf\s+([0-9.]+)x", shown)
    assert bar, shown[-500:]
    (line,) = stdout.strip().splitlines()
    assert f"rtf {rtf:.2f}x" in line
    assert float(bar[-1]) == rtf                       # the bar's last figure is the summary's
    assert re.findall(r"sim\s+([0-9.]+)/", shown)[-1] == "1.00"   # ... drawn with the run's last step


def test_progress_shows_the_loop_rtf_and_ends_on_the_summarys():
    scenario = scenarios.load("pingpong")
    stream = io.StringIO()
    bar = ProgressBar(scenario, stream)
    bar(100, 0.5)                                      # 1 s of sim time in 0.5 s of the loop
    assert stream.getvalue().endswith("rtf    2.00x")
    bar.close({"steps": 2000, "rtf": 1.87})
    assert stream.getvalue().split("\r")[-1] == f"[{'#' * 30}] sim    20.00/20.00 s  rtf    1.87x\n"

    stream = io.StringIO()
    lines = ProgressLines(scenario, stream, every_s=10.0)
    lines(100, 1.0)
    lines.close({"steps": 100, "rtf": 1.0, "wall_time_s": 3.0, "startup_s": 2.0})
    assert stream.getvalue() == ""                     # nothing logged during the run: nothing at its end
    lines(1000, 10.0)
    lines.close({"steps": 2000, "rtf": 0.95, "wall_time_s": 23.1, "startup_s": 2.0})
    assert stream.getvalue().splitlines() == [
        "skyground: sim 10.00/20.00 s, wall 10 s, rtf 1.00x",
        "skyground: sim 20.00/20.00 s, wall 21 s, rtf 0.95x",
    ]


def test_the_summarys_rtf_leaves_start_up_out():
    from bridge.summary import build_summary

    summary = build_summary(scenarios.load("pingpong"), steps=2000, wall_s=13.0, loop_s=8.0, summaries={},
                            error=None, stopped_by_user=False, barrier={"mode": "tick"})
    assert summary["rtf"] == 2.5 and summary["startup_s"] == 5.0
