"""Benchmark of the several-relays mission: multi-process bus against the in-process bus.

``run_bench()`` runs the bundled ``relays-cooperative`` scenario (3 quadrotor relays in one
vehicle process, 4 rovers in another, the channel service, 4 sensor controllers, 3 relay
learners and 2 monitors: 15 participants) as real processes over zenoh (``skyground run``)
and, alternated with it in the same call, the same participants on the in-process bus
(``skyground run --in-process``). Each is measured ``repeats`` times and the medians are
reported with every sample (run-to-run scatter on a shared two-core machine is large), with
each participant's median CPU per step from the bus run. Figures, not assertions:
``python -m mission.relays.bench`` prints them.
"""

from __future__ import annotations

import json
import os
import statistics

from bridge.bench_run import timed_run

SCENARIO = "relays-cooperative"


def _run(scenario: str, sim_s: float, in_process: bool) -> tuple[dict, float]:
    """One ``skyground run`` on the multi-process or the in-process bus; summary and wall time."""
    return timed_run(scenario, sim_s, *(["--in-process"] if in_process else []))


def run_bench(scenario: str = SCENARIO, sim_s: float = 12.0, repeats: int = 3) -> dict:
    """Measure ``scenario`` on both buses ``repeats`` times, alternated; the figures."""
    bus, local, startup, command = [], [], [], []
    step_cpu: dict[str, list[float]] = {}
    for _ in range(repeats):
        summary, wall = _run(scenario, sim_s, in_process=False)
        bus.append(float(summary["rtf"]))
        startup.append(float(summary.get("startup_s", 0.0)))
        command.append(wall)
        for name, figures in summary.get("cpu", {}).items():
            step_cpu.setdefault(name, []).append(figures["step_us"])
        local.append(float(_run(scenario, sim_s, in_process=True)[0]["rtf"]))
    rtf, rtf_local = statistics.median(bus), statistics.median(local)
    return {
        "scenario": scenario,
        "sim_time_s": sim_s,
        "rtf": rtf,
        "rtf_runs": bus,
        "in_process_rtf": rtf_local,
        "in_process_runs": local,
        "bus_over_in_process": round(rtf / rtf_local, 3),
        "target": {"bus_over_in_process": 0.6, "rtf": 1.0},
        "bus_startup_s": round(statistics.median(startup), 3),
        "command_wall_time_s": round(statistics.median(command), 3),
        "participants_step_cpu_us": {name: statistics.median(v) for name, v in sorted(step_cpu.items())},
        "total_step_cpu_us": round(sum(statistics.median(v) for v in step_cpu.values()), 1),
        "repeats": repeats,
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def main() -> None:
    print(json.dumps(run_bench(), indent=2))


if __name__ == "__main__":
    main()
