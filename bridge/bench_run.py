"""Timed ``skyground run`` calls for the mission benchmarks (``skyground bench missions``).

:func:`timed_run` is one run; :func:`compare_buses` measures a scenario on the
multi-process bus and, alternated with it in the same call, the same participants on the
in-process bus, with each participant's CPU per step from the bus run.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from bridge import application


def timed_run(scenario: str, sim_s: float, *options: str, timeout_s: float = 1200.0) -> tuple[dict, float]:
    """Run ``scenario`` for ``sim_s`` simulated seconds in a temporary folder.

    ``options`` are further ``skyground run`` arguments (``--in-process``, ``--set k=v``).
    Returns its summary.json and the command's wall time, s.

    Raises
    ------
    RuntimeError
        If the run exits non-zero, with the end of its stderr.
    """
    with tempfile.TemporaryDirectory(prefix="skyground-bench-") as tmp:
        out = Path(tmp) / "run"
        start = time.perf_counter()
        result = subprocess.run([*application.command(), "run", scenario, "--out", str(out),
                                 "--duration", str(sim_s), "--no-progress", *options],
                                capture_output=True, text=True, timeout=timeout_s)
        wall = time.perf_counter() - start
        if result.returncode != 0:
            raise RuntimeError(f"{scenario} run failed: {result.stderr.strip()[-400:]}")
        return json.loads((out / "summary.json").read_text()), wall


def compare_buses(scenario: str, sim_s: float, repeats: int, targets: dict | None = None) -> dict:
    """Real-time factor of ``scenario`` on the multi-process and the in-process bus.

    Each bus is measured ``repeats`` times, alternated; the medians are reported with every
    sample (run-to-run scatter on a shared two-core machine is large), and each
    participant's median CPU per step on the multi-process bus. ``targets`` is copied into
    the report for the reader (figures, not assertions).
    """
    bus, local, startup, command = [], [], [], []
    step_cpu: dict[str, list[float]] = {}
    for _ in range(repeats):
        summary, wall = timed_run(scenario, sim_s)
        bus.append(float(summary["rtf"]))
        startup.append(float(summary.get("startup_s", 0.0)))
        command.append(wall)
        for name, figures in summary.get("cpu", {}).items():
            step_cpu.setdefault(name, []).append(figures["step_us"])
        local.append(float(timed_run(scenario, sim_s, "--in-process")[0]["rtf"]))
    rtf, rtf_local = statistics.median(bus), statistics.median(local)
    return {
        "scenario": scenario,
        "sim_time_s": sim_s,
        "rtf": rtf,
        "rtf_runs": bus,
        "in_process_rtf": rtf_local,
        "in_process_runs": local,
        "bus_over_in_process": round(rtf / rtf_local, 3),
        "target": dict(targets or {}),
        "bus_startup_s": round(statistics.median(startup), 3),
        "command_wall_time_s": round(statistics.median(command), 3),
        "participants_step_cpu_us": {name: statistics.median(v) for name, v in sorted(step_cpu.items())},
        "total_step_cpu_us": round(sum(statistics.median(v) for v in step_cpu.values()), 1),
        "repeats": repeats,
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
