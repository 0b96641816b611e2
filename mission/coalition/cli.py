"""``skyground coalition``: solve a user's fleet and task; reproduce Figs. 5.4 and 5.5.

    skyground coalition solve FLEET.toml [--json]
    skyground coalition solve --scenario SCENARIO [--json]    (capabilities from the models, roles)
    skyground coalition sweep-epsilon [--out DIR] [--seed S] [--trials T]
    skyground coalition sweep-diameter [--out DIR] [--seed S] [--trials T]
    skyground coalition feasibility [--draws D] [--seed S]

The solvers (scipy.optimize, ~0.5 s to import) are imported by the commands that run them,
not with the parser, so every other ``skyground`` command starts without them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from typing import TYPE_CHECKING

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_OK
from bridge.figure_files import add_plot_format_argument
from mission.coalition import fleet
from mission.coalition.model import CoalitionInputError, InfeasibleTask

if TYPE_CHECKING:
    from mission.coalition.solution import Solution

SWEEPS = {
    "epsilon": dict(start=0.1, stop=0.9, step=0.05, help="Fig. 5.4: epsilon 0.1-0.9 step 0.05"),
    "diameter": dict(start=5.0, stop=150.0, step=5.0, help="Fig. 5.5: diameter 5-150 step 5 (epsilon 0.5)"),
}


def add_coalition_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser("coalition", help="coalition formation (Chapter 5): solve, sweeps",
                                   description="Form a coalition of heterogeneous agents for a task (Ch. 5).")
    what = parser.add_subparsers(dest="what", required=True)
    solve = what.add_parser("solve", help="the coalition of a fleet and task in a TOML file, or of a scenario",
                            description="Print the coalition of Algorithm 5.2 and the optimum for FILE "
                            "(see docs/coalition.md for the format), or, with --scenario, the capability "
                            "vectors its planner derives from the models (with their sources), the roles' "
                            "requirements, both coalitions and the roles.")
    solve.add_argument("file", type=Path, nargs="?", help="TOML with [task] requires = {...} and [agents]")
    solve.add_argument("--scenario", help="a bundled scenario or file whose planner has a roles table")
    solve.add_argument("--json", action="store_true", help="print JSON")
    solve.add_argument("--time-limit", type=float, default=60.0, help="seconds for the MILP (default 60)")
    solve.set_defaults(handler=_solve)
    for name, spec in SWEEPS.items():
        sub = what.add_parser(f"sweep-{name}", help=spec["help"], description=spec["help"]
                              + "; writes CSV and PNG (Sec. 5.4: M = 5, N = 20, gamma = 5, Gamma = 50).")
        sub.add_argument("--out", type=Path, default=Path("."), help="output folder (default .)")
        sub.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
        sub.add_argument("--trials", type=int, default=10, help="trials per point (default 10)")
        for bound in ("start", "stop", "step"):
            sub.add_argument(f"--{bound}", type=float, default=spec[bound], help=f"default {spec[bound]:g}")
        sub.add_argument("--no-progress", action="store_true", help="no progress bar")
        add_plot_format_argument(sub)
        sub.set_defaults(handler=_sweep, sweep=name)
    feas = what.add_parser("feasibility", help="probability that a coalition exists, against epsilon (Fig. 5.4)",
                           description="Fraction of random instances (5.22) for which (5.14) holds.")
    feas.add_argument("--draws", type=int, default=2000, help="instances per epsilon (default 2000)")
    feas.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    feas.set_defaults(handler=_feasibility)
    return parser


def _feasibility(args) -> int:
    from mission.coalition import sweep

    if args.draws < 1:
        return _fail("--draws must be >= 1")
    for epsilon, fraction in sweep.feasibility(sweep.frange(0.1, 0.9, 0.05), args.draws, args.seed):
        print(f"epsilon {epsilon:4.2f}: a coalition exists in {fraction:6.1%} of {args.draws} draws")
    return EXIT_OK


def _fail(message: str) -> int:
    print(f"skyground coalition: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _table(task: str, method: str, s: Solution) -> str:
    p = s.problem
    width = max(len("required w^tau"), *(len(a) for a in s.names))
    cols = [max(8, len(r)) for r in p.resources]
    head = f"{'agent':<{width}}  " + "  ".join(f"{r:>{c}}" for r, c in zip(p.resources, cols))

    def line(label, values):
        return f"{label:<{width}}  " + "  ".join(f"{v:>{c}.4g}" for v, c in zip(values, cols))

    lines = [f"task {task!r}: coalition of {s.cardinality} of {p.n_agents} agents ({method})", head]
    lines += [line(p.agents[i], p.capabilities[i]) for i in s.members]
    lines += [line("w^C (5.12)", s.vector), line("required w^tau", p.requirement),
              f"surplus w = {s.surplus:.6g}   heterogeneity H (5.21, ln) = {s.heterogeneity:.6g}"]
    return "\n".join(lines)


def _solve(args) -> int:
    from mission.coalition.solution import heuristic, optimum

    if (args.file is None) == (args.scenario is None):
        return _fail("solve takes a fleet FILE or --scenario SCENARIO (one of them)")
    if args.scenario is not None:
        return _solve_scenario(args)
    try:
        task, problem = fleet.load(args.file)
        h = heuristic(problem)
    except CoalitionInputError as exc:
        return _fail(str(exc))  # already names the file
    except InfeasibleTask as exc:
        return _fail(f"{args.file}: {exc}")
    if not args.time_limit > 0:
        return _fail("--time-limit must be > 0")
    o, proven = optimum(problem, args.time_limit)
    gap = h.cardinality - o.cardinality
    if args.json:
        print(json.dumps({"task": task, "heuristic": h.as_dict(),
                          "optimum": {**o.as_dict(), "proven": proven}, "gap_agents": gap}, indent=2))
        return EXIT_OK
    print(_table(task, "Algorithm 5.2", h))
    print()
    print(_table(task, "optimum: fewest agents, then least surplus (MILP" + ("" if proven else ", time limit") + ")", o))
    print(f"\noptimality gap of Algorithm 5.2: {gap} agent(s)")
    return EXIT_OK


def _sweep(args) -> int:
    from mission.coalition import sweep

    if args.trials < 1:
        return _fail("--trials must be >= 1")
    if not args.step > 0 or args.stop < args.start:
        return _fail("need --step > 0 and --stop >= --start")
    if args.sweep == "epsilon" and not 0 <= args.start <= args.stop <= 1:
        return _fail("epsilon must lie in [0, 1]")
    if args.sweep == "diameter" and (args.start < 0 or any(v != int(v) for v in (args.start, args.step))):
        return _fail("the diameter takes whole numbers >= 0 (integer requirements)")
    experiment = sweep.Experiment(args.sweep, sweep.frange(args.start, args.stop, args.step), trials=args.trials)
    rows = sweep.run(experiment, args.seed, progress=not args.no_progress and sys.stderr.isatty())
    paths = sweep.write_outputs(args.out, experiment, rows, args.seed, args.plot_format)
    for r in sweep.means(rows):
        w, w_opt = ("   -  ", "   -  ") if not r["feasible"] else (f"{r['w_mean_feasible']:6.3f}",
                                                                    f"{r['w_opt_mean_feasible']:6.3f}")
        print(f"{args.sweep} {r['value']:>6g}: feasible {r['feasible']}/{r['trials']}  "
              f"c {r['c_mean']:5.2f} (opt {r['c_opt_mean']:5.2f})  "
              f"over the feasible: w {w} (opt {w_opt})  H {r['H_mean']:8.4f}")
    print("  ".join(str(p) for p in paths.values()))
    return EXIT_OK


def _solve_scenario(args) -> int:
    from bridge.scenario import ScenarioError, check_parameters, load
    from mission.coalition.capabilities import UNITS
    from mission.coalition.planner import flown, team_record

    try:
        parsed = check_parameters(load(args.scenario))
    except ScenarioError as exc:
        return _fail(str(exc))
    planners = [(name, p) for name, p in parsed.items() if getattr(p, "roles", None)]
    if len(planners) != 1:
        return _fail(f"{args.scenario}: needs exactly one mission.coalition.planner with a roles table, "
                     f"found {len(planners)}")
    name, params = planners[0]
    d = params.derived()
    team = d.team
    if args.json:
        print(json.dumps({
            "planner": name, "task": params.task,
            "capabilities": {v: {r: c.to_json() for r, c in vec.items()} for v, vec in d.vectors.items()},
            "roles_needed": {r.name: {res: {"amount": n.amount, "why": n.why} for res, n in r.needs.items()}
                             for r in d.task.roles},
            "heuristic": team.heuristic.as_dict(), "optimum": {**team.optimum.as_dict(), "proven": team.proven},
            "team": {**team_record(team), **flown(team).as_dict()},
            "roles": [r.to_json() for r in team.assignment.roles]}, indent=2))
        return EXIT_OK
    print(f"capability vectors (5.7) derived from the models of {args.scenario} (planner {name!r}):")
    for vehicle, vector in d.vectors.items():
        amounts = ", ".join(f"{r} {c.amount:.4g} {c.unit}" for r, c in vector.items()) or "nothing"
        print(f"  {vehicle}: {amounts}")
        for r, c in vector.items():
            print(f"      {r}: {c.source}")
    print(f"\nroles of task {params.task!r} and what each holder needs:")
    for role in d.task.roles:
        needs = "; ".join(f"{r} >= {n.amount:.4g} {UNITS[r]} ({n.why})" for r, n in role.needs.items())
        print(f"  {role.name} ({role.kind}): {needs}")
    print("\nW^A counts a vehicle's resource only up to one role's need, and 0 below it "
          "(docs/coalition.md, Roles):\n")
    print(_table(params.task, "Algorithm 5.2", team.heuristic))
    print()
    print(_table(params.task, "optimum: fewest agents, then least surplus (MILP"
                 + ("" if team.proven else ", node limit") + ")", team.optimum))
    print(f"\nroles ({'Algorithm 5.2' if params.method == 'heuristic' else 'the MILP'}'s coalition; released: {', '.join(team.released) or 'none'}; "
          f"added: {', '.join(team.added) or 'none'}):")
    for role in team.assignment.roles:
        extra = f"  {json.dumps(role.params, sort_keys=True)}" if role.params else ""
        print(f"  {role.name:<8} {role.vehicle}{extra}")
    return EXIT_OK
