"""Timed ``skyground run`` calls for the mission benchmarks (``skyground bench missions``).

:func:`timed_run` is one run with what it reports of itself; :func:`bus_figures` its figures
on either bus: the rtf, each participant's CPU seconds per simulated second and each
process's peak resident memory (``summary.json`` ``cpu``, docs/outputs.md). A
:class:`BusSamples` collects the runs of one bus and reports their medians;
:func:`compare_buses` measures a scenario on the multi-process bus and, alternated with it
in the same call, the same participants on the in-process bus.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from bridge import application


@dataclass(frozen=True)
class TimedRun:
    """One finished ``skyground run``.

    Attributes
    ----------
    summary : dict
        Its summary.json.
    wall_s : float
        The command's wall time, start-up included, s.
    command_cpu_s : float
        CPU of the command and every process it waited for (the participants on the
        multi-process bus), user + system, start-up included, s (``wait4``).
    """

    summary: dict
    wall_s: float
    command_cpu_s: float


def timed_run(scenario: str, sim_s: float, *options: str, timeout_s: float = 1200.0) -> TimedRun:
    """Run ``scenario`` for ``sim_s`` simulated seconds in a temporary folder.

    ``options`` are further ``skyground run`` arguments (``--in-process``, ``--set k=v``).

    Raises
    ------
    RuntimeError
        If the run exits non-zero or outlasts ``timeout_s``, with the end of its stderr.
    """
    with tempfile.TemporaryDirectory(prefix="skyground-bench-") as tmp:
        out, errors = Path(tmp) / "run", Path(tmp) / "stderr"
        with errors.open("w") as stderr:
            start = time.perf_counter()
            proc = subprocess.Popen([*application.command(), "run", scenario, "--out", str(out),
                                     "--duration", str(sim_s), "--no-progress", *options],
                                    stdout=subprocess.DEVNULL, stderr=stderr)
            status, usage = _wait(proc, timeout_s)
            wall = time.perf_counter() - start
        if status is None:
            raise RuntimeError(f"{scenario} run outlasted {timeout_s} s: {errors.read_text().strip()[-400:]}")
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"{scenario} run failed: {errors.read_text().strip()[-400:]}")
        summary = json.loads((out / "summary.json").read_text())
    return TimedRun(summary, wall, usage.ru_utime + usage.ru_stime)


def _wait(proc: subprocess.Popen, timeout_s: float):
    """``(status, rusage)`` of ``proc`` once it exits (``os.wait4``: its own CPU and that of
    the children it waited for); ``(None, None)`` and the process killed after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
                return status, usage
            time.sleep(0.05)
        return None, None
    finally:
        if proc.returncode is None:  # timed out, or interrupted (Ctrl-C): no run left behind
            proc.kill()
            proc.wait()


def bus_figures(run: TimedRun) -> dict:
    """The figures of one run: ``rtf``; per participant ``cpu_s_per_sim_s`` (its own thread
    CPU in its step and deferred work, summary.json ``step_us`` + ``deferred_us``), on the
    multi-process bus ``process_cpu_s_per_sim_s`` (its whole process, zenoh's threads
    included) and ``max_rss_mb`` (its process's peak); in process the one process's
    ``max_rss_mb``; and ``command_cpu_s_per_sim_s``, every process of the run together,
    start-up included."""
    summary = run.summary
    sim_s = float(summary["sim_time_s"])
    participants, process_rss = {}, []
    for name, cpu in sorted(summary.get("cpu", {}).items()):
        row = {"cpu_s_per_sim_s": (cpu["step_us"] + cpu["deferred_us"]) * 1e-6 * cpu["steps"] / sim_s}
        if "process_cpu_s" in cpu:  # a process of its own: the multi-process bus
            row["process_cpu_s_per_sim_s"] = cpu["process_cpu_s"] / sim_s
            row["max_rss_mb"] = cpu["max_rss_mb"]
        elif cpu.get("max_rss_mb") is not None:
            process_rss.append(cpu["max_rss_mb"])
        participants[name] = row
    figures = {"rtf": float(summary["rtf"]), "startup_s": float(summary.get("startup_s", 0.0)),
               "command_wall_time_s": run.wall_s, "command_cpu_s_per_sim_s": run.command_cpu_s / sim_s,
               "participants": participants}
    if process_rss:
        figures["max_rss_mb"] = max(process_rss)
    return figures


@dataclass
class BusSamples:
    """The :func:`bus_figures` of repeated runs of one scenario on one bus."""

    runs: list[dict] = field(default_factory=list)

    def add(self, run: TimedRun) -> dict:
        """Add ``run``; return its figures."""
        self.runs.append(bus_figures(run))
        return self.runs[-1]

    def report(self) -> dict:
        """Every figure's median over the runs (3 significant decimals), and the rtf of each run."""
        report = {"rtf": statistics.median(r["rtf"] for r in self.runs),
                  "rtf_runs": [r["rtf"] for r in self.runs]}
        for key in ("startup_s", "command_wall_time_s", "command_cpu_s_per_sim_s", "max_rss_mb"):
            values = [r[key] for r in self.runs if key in r]
            if values:
                report[key] = round(statistics.median(values), 3)
        names = sorted({name for r in self.runs for name in r["participants"]})
        report["participants"] = {
            name: {key: round(statistics.median(values), 4 if key.endswith("sim_s") else 1)
                   for key, values in _columns(r["participants"].get(name, {}) for r in self.runs).items()}
            for name in names}
        return report


def _columns(rows) -> dict[str, list[float]]:
    columns: dict[str, list[float]] = {}
    for row in rows:
        for key, value in row.items():
            columns.setdefault(key, []).append(value)
    return columns


def compare_buses(scenario: str, sim_s: float, repeats: int, targets: dict | None = None) -> dict:
    """Real-time factor, CPU and memory of ``scenario`` on the multi-process and the in-process bus.

    Each bus is measured ``repeats`` times, alternated; the medians are reported with every
    rtf sample (run-to-run scatter on a shared two-core machine is large), per bus under
    ``buses`` (:meth:`BusSamples.report`). ``targets`` is copied into the report for the
    reader (figures, not assertions).
    """
    bus, local = BusSamples(), BusSamples()
    step_cpu: dict[str, list[float]] = {}
    for _ in range(repeats):
        run = timed_run(scenario, sim_s)
        bus.add(run)
        for name, figures in run.summary.get("cpu", {}).items():
            step_cpu.setdefault(name, []).append(figures["step_us"])
        local.add(timed_run(scenario, sim_s, "--in-process"))
    multi, single = bus.report(), local.report()
    return {
        "scenario": scenario,
        "sim_time_s": sim_s,
        "rtf": multi["rtf"],
        "rtf_runs": multi["rtf_runs"],
        "in_process_rtf": single["rtf"],
        "in_process_runs": single["rtf_runs"],
        "bus_over_in_process": round(multi["rtf"] / single["rtf"], 3),
        "target": dict(targets or {}),
        "bus_startup_s": multi["startup_s"],
        "command_wall_time_s": multi["command_wall_time_s"],
        "participants_step_cpu_us": {name: statistics.median(v) for name, v in sorted(step_cpu.items())},
        "total_step_cpu_us": round(sum(statistics.median(v) for v in step_cpu.values()), 1),
        "buses": {"multi_process": multi, "in_process": single},
        "repeats": repeats,
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
