"""Stops that lose nothing: SIGINT, SIGTERM and SIGHUP, repeated, end an
in-process run at a step boundary with every CSV row of the steps ``summary.json``
reports, and none after.

The fast tests deliver real signals (``os.kill`` of this process) from inside a
participant's step or its deferred row write, the places where a stop used to land
between a step and its file output; the slow one stops real ``skyground run lift
--in-process`` commands with ``timeout``. Repeated signals to a multi-process run end it
the same way. A reader of standard output that goes away
(``skyground list | head -1``) ends the command quietly.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridge.timeseries import TimeSeriesWriter
from conftest import REPO, read_summary, signalled_lift_run, skyground_processes, wait_rows
from mission.lift.participant import LiftParticipant

STEP_S = 0.01  # the lift scenario's bus step
# the one line of a stop while the command imports its modules, or reads the scenario
STARTING_LINES = ("skyground: stopped by SIGTERM while starting",
                  "skyground: stopped by SIGTERM before the run started")


def rows_of(out: Path) -> tuple[list[int], list[int]]:
    """The bus steps of the rows of quad1.csv and lift.csv.

    quad1 writes the state after step k (t = (k + 1) dt); lift writes step k at t = k dt.
    """
    with open(out / "quad1.csv", newline="") as f:
        quad = [round(float(row["t_s"]) / STEP_S) - 1 for row in csv.DictReader(f)]
    with open(out / "lift.csv", newline="") as f:
        lift = [round(float(row["t_s"]) / STEP_S) for row in csv.DictReader(f)]
    return quad, lift


def assert_rows_up_to(out: Path, steps: int) -> None:
    """Every row of steps 0 .. steps - 1, once each, in order, and nothing after."""
    quad, lift = rows_of(out)
    assert quad == list(range(steps)), (quad[:3], quad[-3:], steps)
    assert lift and lift == list(range(lift[0], steps)), (lift[:3], lift[-3:], steps)


def signal_on_call(monkeypatch, cls, method: str, call: int, signals: tuple[signal.Signals, ...]) -> None:
    """Make the ``call``-th call of ``cls.method`` send ``signals`` to this process, after
    the real method ran (its row queued, or written)."""
    original = getattr(cls, method)
    calls = []

    def wrapped(self, *args):
        result = original(self, *args)
        calls.append(None)
        if len(calls) == call:
            for sig in signals:
                os.kill(os.getpid(), sig)
        return result

    monkeypatch.setattr(cls, method, wrapped)


@pytest.mark.parametrize("signals, steps, stopped_by, plots", [
    # lift (the last participant) queued step 450's row: the step completes, with its row
    ((signal.SIGTERM,), 451, "SIGTERM", True),
    # a second signal inside the step gives it up as a whole: rows and steps end at 449
    ((signal.SIGTERM, signal.SIGTERM), 450, "SIGTERM", True),
    ((signal.SIGINT, signal.SIGTERM, signal.SIGHUP), 450, "SIGINT", False),
])
def test_signal_inside_a_step_loses_no_row(cli_here, tmp_path, monkeypatch, signals, steps, stopped_by, plots):
    # the lift participant steps after quad1; past the maneuver's start (4.05 s) its plots
    # close lift.csv in finish, where a row still queued used to meet a closed file
    signal_on_call(monkeypatch, LiftParticipant, "step", 451, signals)
    out = tmp_path / "run"
    result = cli_here("run", "lift", "--in-process", "--no-progress", "--duration", "5",
                      "--set", f"lift.plots={str(plots).lower()}", "--out", str(out))
    summary = read_summary(out)
    assert summary["error"] is None and summary["steps"] == steps, summary["error"]
    assert summary["stopped_by"] == stopped_by and summary["stopped_by_user"] is True
    assert summary["completed"] is (stopped_by == "SIGINT")
    assert result.returncode == (0 if stopped_by == "SIGINT" else 1), result.stderr
    assert result.stderr == "" and f"({steps} steps" in result.stdout and f"stopped by {stopped_by}" in result.stdout
    assert "lifted" in summary["participants"]["lift"]
    assert bool(summary["participants"]["lift"].get("plots")) is plots
    assert_rows_up_to(out, steps)


def test_signals_during_file_output_and_finish_change_nothing(cli_here, tmp_path, monkeypatch):
    # two SIGHUPs while lift writes step 30's row (its deferred record write; quad1 writes
    # its rows with `write`), a SIGTERM while it finishes: the step's file output
    # completes, the run stops after it, the finish is not cut short
    signal_on_call(monkeypatch, TimeSeriesWriter, "write_record", 25, (signal.SIGHUP, signal.SIGHUP))
    signal_on_call(monkeypatch, LiftParticipant, "finish", 1, (signal.SIGTERM,))
    out = tmp_path / "run"
    result = cli_here("run", "lift", "--in-process", "--no-progress", "--duration", "1",
                      "--set", "lift.plots=false", "--out", str(out))
    summary = read_summary(out)
    _, lift = rows_of(out)
    assert lift[24] == 30  # the 25th row is step 30's (lift's rows start at step 6)
    assert summary["steps"] == 31 and summary["stopped_by"] == "SIGHUP" and summary["completed"] is False
    assert result.returncode == 1 and result.stderr == "", result.stderr
    assert_rows_up_to(out, 31)


def test_signal_while_the_participants_start(cli_here, tmp_path, monkeypatch):
    # the stop comes before step 0: every participant finishes without a step
    signal_on_call(monkeypatch, LiftParticipant, "__init__", 1, (signal.SIGTERM,))
    out = tmp_path / "run"
    result = cli_here("run", "lift", "--in-process", "--no-progress", "--out", str(out))
    summary = read_summary(out)
    assert result.returncode == 1 and result.stderr == "", result.stderr
    assert summary["steps"] == 0 and summary["stopped_by"] == "SIGTERM" and summary["error"] is None
    assert summary["participants"]["quad1"]["vehicles"]["quad1"]["max_altitude_m"] is None
    assert (out / "lift.csv").read_text().count("\n") == 1  # the header


def test_signal_after_the_last_step_stops_nothing(cli_here, tmp_path, monkeypatch):
    signal_on_call(monkeypatch, LiftParticipant, "finish", 1, (signal.SIGTERM, signal.SIGTERM))
    out = tmp_path / "run"
    result = cli_here("run", "lift", "--in-process", "--no-progress", "--duration", "0.5",
                      "--set", "lift.plots=false", "--out", str(out))
    summary = read_summary(out)
    assert result.returncode == 0, result.stderr
    assert summary["completed"] is True and summary["stopped_by"] is None and summary["steps"] == 50
    assert_rows_up_to(out, 50)


@pytest.mark.parametrize("signals, gap_s", [
    ((signal.SIGTERM, signal.SIGTERM), 0.01),  # the second while the coordinator stops
    ((signal.SIGINT, signal.SIGTERM, signal.SIGHUP), 0.2),  # ... while the children exit
])
@pytest.mark.slow
def test_repeated_signals_stop_the_bus_cleanly(tmp_path, monkeypatch, signals, gap_s):
    mark = f"repeated-{os.getpid()}-{len(signals)}"
    monkeypatch.setenv("SKYGROUND_TEST_MARK", mark)
    out = tmp_path / "run"
    result = signalled_lift_run(out, 200, signals, gap_s)
    summary = read_summary(out)
    first = signals[0].name
    assert summary["error"] is None and summary["stopped_by"] == first, summary["error"]
    assert summary["completed"] is (first == "SIGINT")
    assert result.returncode == (0 if first == "SIGINT" else 1) and result.stderr == "", result
    assert f"stopped by {first}" in result.stdout and "lifted" in summary["participants"]["lift"]
    assert_rows_up_to(out, summary["steps"])
    assert not skyground_processes(mark)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=lambda sig: sig.name)
@pytest.mark.slow
def test_a_signal_to_every_process_of_the_run_stops_it_cleanly(tmp_path, monkeypatch, sig):
    # systemd (KillMode=control-group) and Slurm (scancel, a time limit) signal every
    # process, not the launcher alone: the participants take part in its stop
    mark = f"everyone-{os.getpid()}-{sig.name}"
    monkeypatch.setenv("SKYGROUND_TEST_MARK", mark)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "skyground", "run", "lift", "--no-progress", "--out", str(out)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_rows(out / "quad1.csv", 200)
        everyone = skyground_processes(mark)
        assert len(everyone) == 3  # the launcher, quad1, lift
        for pid in everyone:
            os.kill(pid, sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    summary = read_summary(out)
    assert summary["error"] is None and summary["stopped_by"] == sig.name, summary["error"]
    assert proc.returncode == 1 and stderr == "" and f"stopped by {sig.name}" in stdout, stderr
    assert "lifted" in summary["participants"]["lift"]
    assert_rows_up_to(out, summary["steps"])
    assert not skyground_processes(mark)


@pytest.mark.slow
def test_signal_after_the_last_step_of_a_bus_run_stops_nothing(tmp_path):
    out = tmp_path / "run"
    # every step is done at 501 lines; lift draws its plots (about 1 s)
    result = signalled_lift_run(out, 501, (signal.SIGTERM,), 0.0, "--duration", "5")
    summary = read_summary(out)
    assert summary["steps"] == 500 and summary["stopped_by"] is None and summary["completed"] is True
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert summary["participants"]["lift"]["plots"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda sig: sig.name)
def test_signal_while_the_command_imports(tmp_path, sig):
    # 0.3 s in, the command is importing its modules (about 1 s here, more when loaded)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "skyground", "run", "lift", "--in-process", "--out", str(out)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1 and stderr == f"skyground: stopped by {sig.name} while starting\n", stderr
    assert not out.exists()


def _timed_out_run(out: Path, limit_s: float) -> tuple[subprocess.CompletedProcess, Path]:
    # 60 s simulated: on a quiet host the whole 21 s lift takes 5 s in process, so a stop at
    # T = 4 s could land after its last step (a completed run), not mid-run as this test needs
    command = ["timeout", "--preserve-status", "-k", "3", f"{limit_s:g}",
               sys.executable, "-m", "skyground", "run", "lift", "--in-process", "--no-progress",
               "--duration", "60", "--out", str(out)]
    return subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=60), out


@pytest.mark.slow
@pytest.mark.alone
def test_timeout_stops_in_process_runs_cleanly(tmp_path):
    """20 runs of ``timeout -k 3 T skyground run lift --in-process``, T from 2 to 4 s, one
    at a time (``--preserve-status``: the command's own exit code; 128 + SIGTERM when the
    signal's default action killed it; SIGKILL kills ``timeout`` too).

    Each must end by itself within the 3 s before SIGKILL. Lift's finish (importing
    matplotlib, drawing its figures) and the exit take 1.4-2.3 s of them alone at a load
    of 2.5-3 on the 2 cores here; two runs at a time went past 3 s in 2 of 20 runs, and
    so does one at a time at a load of 5 (docs/bus.md, Stops).
    """
    limits = [2 + 2 * i / 19 for i in range(20)]
    runs = [_timed_out_run(tmp_path / f"run{i}", t) for i, t in enumerate(limits)]
    stepping = 0
    for (result, out), limit_s in zip(runs, limits, strict=True):
        what = f"T={limit_s:.2f}: exit {result.returncode}, stderr {result.stderr[-500:]!r}"
        assert "Traceback" not in result.stderr and result.returncode != -signal.SIGKILL, what  # not SIGKILLed
        if not out.exists():
            # the signal came while the command was still starting: one line, or (during
            # Python's own start-up, before skyground/__main__.py) SIGTERM's default action
            assert (result.returncode == 1 and result.stderr.strip() in STARTING_LINES) or \
                result.returncode == 128 + signal.SIGTERM, what
            continue
        summary = read_summary(out)
        assert summary["error"] is None and summary["completed"] is False, what
        assert summary["stopped_by"] == "SIGTERM" and result.returncode == 1, what
        assert result.stderr == "" and "stopped by SIGTERM" in result.stdout, what
        if summary["steps"] > 10:  # lift writes its first row at step 6
            assert_rows_up_to(out, summary["steps"])
        stepping += 1
    assert stepping >= 10, f"only {stepping} of 20 runs were stepping when stopped: too loaded to tell"
