"""Benchmark of the lift mission: real-time factor on the bus against the in-process loop.

``run_bench()`` runs the bundled ``lift`` scenario as real processes over zenoh (the
``skyground run`` command, in a temporary folder) and, in the same call, the identical
closed loop in one process without the bus (:mod:`mission.lift.harness`), and reports
both real-time factors and their ratio (the cost of the bus and process boundaries).
Figures, not assertions: ``python -m mission.lift.bench`` prints them as JSON.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mission.lift.harness import HarnessSetup, run_closed_loop


def run_bench(scenario: str = "lift", experiment: str = "exp1", sim_s: float = 21.0) -> dict:
    """Measure the bus run of ``scenario`` and the in-process baseline; return the figures."""
    with tempfile.TemporaryDirectory(prefix="skyground-bench-") as tmp:
        out = Path(tmp) / "run"
        start = time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "bridge", "run", scenario, "--out", str(out),
                                 "--duration", str(sim_s), "--no-progress"],
                                capture_output=True, text=True, timeout=600)
        wall_bus = time.perf_counter() - start
        if result.returncode != 0:
            raise RuntimeError(f"{scenario} run failed: {result.stderr.strip()[-400:]}")
        summary = json.loads((out / "summary.json").read_text())
    start = time.perf_counter()
    run_closed_loop(experiment, HarnessSetup(duration_s=sim_s))
    wall_local = time.perf_counter() - start
    rtf_bus = float(summary["rtf"])
    return {
        "scenario": scenario,
        "sim_time_s": sim_s,
        "rtf": rtf_bus,
        "bus_wall_time_s": round(float(summary["wall_time_s"]), 3),
        "bus_startup_s": round(float(summary.get("startup_s", 0.0)), 3),
        "command_wall_time_s": round(wall_bus, 3),
        "baseline_in_process_rtf": round(sim_s / wall_local, 3),
        "baseline_wall_time_s": round(wall_local, 3),
        "bus_over_baseline": round(rtf_bus / (sim_s / wall_local), 3),
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def main() -> None:
    print(json.dumps(run_bench(), indent=2))


if __name__ == "__main__":
    main()
