"""Benchmark of the data-mule mission: multi-process bus against the in-process bus.

``run_bench()`` runs the bundled ``datamule`` scenario (the lab quadrotor, the sensor node,
the channel service with RF and optical links, the sensor's data store and the mule's
mission: 5 participants) as real processes over zenoh (``skyground run``) and, alternated
with it in the same call, on the in-process bus (``skyground run --in-process``), with
:func:`bridge.bench_run.compare_buses`. The default 30 simulated seconds cover the takeoff,
the search, the hover and the 50 MB upload (done at ~27 s). Figures, not assertions:
``python -m mission.datamule.bench_datamule`` prints them.
"""

from __future__ import annotations

import argparse
import json

from bridge.bench_run import compare_buses

SCENARIO = "datamule"


def run_bench(scenario: str = SCENARIO, sim_s: float = 30.0, repeats: int = 3) -> dict:
    """Measure ``scenario`` on both buses ``repeats`` times, alternated; the figures."""
    return compare_buses(scenario, sim_s, repeats, targets={"bus_over_in_process": 0.6, "rtf": 1.0})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mission.datamule.bench_datamule")
    parser.add_argument("--sim-s", type=float, default=30.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per bus, alternated")
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.sim_s > 0:
        parser.error("--repeats must be >= 1 and --sim-s > 0")
    print(json.dumps(run_bench(sim_s=args.sim_s, repeats=args.repeats), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
