"""Benchmark of the several-relays mission: multi-process bus against the in-process bus.

``run_bench()`` runs the bundled ``relays-cooperative`` scenario (3 quadrotor relays in one
vehicle process, 4 rovers in another, the base station, the channel service, 4 sensor
controllers, 3 relay learners and 2 monitors: 13 participants) as real processes over zenoh (``skyground run``)
and, alternated with it in the same call, the same participants on the in-process bus
(``skyground run --in-process``), with :func:`bridge.bench_run.compare_buses`. Figures, not
assertions:
``python -m mission.relays.bench`` prints them.
"""

from __future__ import annotations

import json

from bridge.bench_run import compare_buses

SCENARIO = "relays-cooperative"


def run_bench(scenario: str = SCENARIO, sim_s: float = 12.0, repeats: int = 3) -> dict:
    """Measure ``scenario`` on both buses ``repeats`` times, alternated; the figures."""
    return compare_buses(scenario, sim_s, repeats, targets={"bus_over_in_process": 0.6, "rtf": 1.0})


def main() -> None:
    print(json.dumps(run_bench(), indent=2))


if __name__ == "__main__":
    main()
