"""Benchmark of the full mission: multi-process bus against the in-process bus.

``run_bench()`` runs the bundled ``full-mission`` scenario (seven vehicles in four vehicle
processes, the base station, the channel service with RF and optical links, the planner,
six role-taking phase participants, the base station's receiver and the timeline: 15
participants) as real processes
over zenoh (``skyground run``) and, alternated with it, on the in-process bus
(``skyground run --in-process``), with :func:`bridge.bench_run.compare_buses`. Figures, not
assertions: ``python -m mission.team.bench`` prints them.
"""

from __future__ import annotations

import json

from bridge.bench_run import compare_buses

SCENARIO = "full-mission"


def run_bench(scenario: str = SCENARIO, sim_s: float = 10.0, repeats: int = 3) -> dict:
    """Measure ``scenario`` on both buses ``repeats`` times, alternated; the figures."""
    return compare_buses(scenario, sim_s, repeats, targets={"bus_over_in_process": 0.6, "rtf": 1.0})


def main() -> None:
    print(json.dumps(run_bench(), indent=2))


if __name__ == "__main__":
    main()
