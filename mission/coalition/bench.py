"""``skyground bench coalition``: Algorithm 5.2 and the MILP optimum on a large random fleet.

One instance of (5.22) with N = 1000 agents and M = 50 resources (epsilon = 0.5, gamma = 5,
Gamma = 50 by default). The heuristic is timed over ``repeats`` runs (median; target < 1 s);
the MILP runs once with a time limit and reports its time, the best coalition found, HiGHS's
lower bound on the cardinality and whether it proved optimality. The gap is the heuristic's
cardinality minus the MILP's (and minus the bound: the most it can be).
"""

from __future__ import annotations

import json
import statistics
import sys
import time

import numpy as np

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_OK
from mission.coalition.generate import random_instance
from mission.coalition.model import surplus


def run_bench(n_agents: int = 1000, n_resources: int = 50, epsilon: float = 0.5, seed: int = 0,
              repeats: int = 5, time_limit_s: float = 60.0) -> dict:
    # the solvers bring scipy.optimize: imported here, not with the ``bench`` parser
    from mission.coalition.exact import minimum_coalition
    from mission.coalition.solution import heuristic

    rng = np.random.default_rng(np.random.SeedSequence([seed]))
    inst = random_instance(rng, n_agents, n_resources, epsilon=epsilon)
    problem = inst.problem
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        h = heuristic(problem)
        times.append(time.perf_counter() - start)
    exact = minimum_coalition(problem, time_limit_s)
    c_opt = len(exact.members)
    bound = int(np.ceil(exact.lower_bound - 1e-6))
    return {
        "instance": {"n_agents": n_agents, "n_resources": n_resources, "epsilon": epsilon, "gamma": 5,
                     "Gamma": 50, "seed": seed, "rows_redrawn_for_5_10": inst.redrawn},
        "heuristic": {"seconds_median": statistics.median(times), "seconds_runs": times,
                      "target_s": 1.0, "target_met": statistics.median(times) < 1.0,
                      "cardinality": h.cardinality, "surplus": h.surplus, "heterogeneity": h.heterogeneity},
        "milp": {"seconds": exact.seconds, "time_limit_s": time_limit_s, "proven_optimal": exact.proven,
                 "cardinality": c_opt, "cardinality_lower_bound": bound,
                 "surplus": surplus(problem, exact.members)},
        "gap_agents": h.cardinality - c_opt,
        "gap_agents_at_most": h.cardinality - bound,
        "milp_over_heuristic_time": exact.seconds / statistics.median(times),
    }


def add_bench_parser(bench_subparsers) -> None:
    """``skyground bench coalition`` under ``skyground bench`` (:mod:`mission.cli`)."""
    parser = bench_subparsers.add_parser("coalition", help="Algorithm 5.2 and the MILP on N = 1000, M = 50")
    parser.add_argument("--json", action="store_true", help="print JSON only (the default output too)")
    parser.add_argument("--agents", type=int, default=1000, help="N (default 1000)")
    parser.add_argument("--resources", type=int, default=50, help="M (default 50)")
    parser.add_argument("--epsilon", type=float, default=0.5, help="probability of a zero entry (default 0.5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the instance (default 0)")
    parser.add_argument("--repeats", type=int, default=5, help="heuristic runs; median reported")
    parser.add_argument("--time-limit", type=float, default=60.0, help="MILP seconds (default 60)")
    parser.set_defaults(handler=_run)


def _run(args) -> int:
    if args.agents < 2 or args.resources < 1 or args.repeats < 1 or not args.time_limit > 0 \
            or not 0 <= args.epsilon < 1:
        print("skyground bench coalition: need --agents >= 2, --resources >= 1, --repeats >= 1, "
              "--time-limit > 0, 0 <= --epsilon < 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    from mission.coalition.model import InfeasibleTask

    try:
        report = run_bench(args.agents, args.resources, args.epsilon, args.seed, args.repeats, args.time_limit)
    except InfeasibleTask as exc:
        print(f"skyground bench coalition: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(json.dumps(report, indent=2))
    return EXIT_OK
