"""The missions' subcommands of ``skyground``: coalition, bench missions, bench coalition.

:func:`register` adds them (``skyground.cli`` collects it with the other packages').
``skyground bench missions`` times each mission's own benchmark (its ``bench`` module's
``run_bench(sim_s=..., repeats=...)``), imported only when it runs; with ``--against
COMMIT``, alternated with that commit's own ``bench missions`` (:mod:`bridge.bench_against`).
"""

from __future__ import annotations

import json
import sys

from bridge.bench_against import AgainstError, add_against_arguments, run_against
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_OK


def _lift(sim_s: float, repeats: int) -> dict:
    from mission.lift.bench import run_bench

    return run_bench(sim_s=sim_s, repeats=repeats)


def _relays(sim_s: float, repeats: int) -> dict:
    from mission.relays.bench import run_bench

    return run_bench(sim_s=sim_s, repeats=repeats)


def _tracking(sim_s: float, repeats: int) -> dict:
    # rtf on both buses and the particle-filter update (N = 2000, vectorised beside the loop)
    from mission.datamule.bench import run_bench

    return run_bench(sim_s=sim_s, repeats=repeats)


def _datamule(sim_s: float, repeats: int) -> dict:
    from mission.datamule.bench_datamule import run_bench

    return run_bench(sim_s=sim_s, repeats=repeats)


def _full_mission(sim_s: float, repeats: int) -> dict:
    from mission.team.bench import run_bench

    return run_bench(sim_s=sim_s, repeats=repeats)


# mission benchmark: (its sim-seconds flag, default, the function taking sim_s and repeats)
MISSION_BENCHES = {
    "lift": ("--sim-s", 21.0, _lift),
    "relays-cooperative": ("--relays-sim-s", 12.0, _relays),
    "optical-tracking": ("--tracking-sim-s", 10.0, _tracking),
    "datamule": ("--datamule-sim-s", 30.0, _datamule),
    "full-mission": ("--full-mission-sim-s", 10.0, _full_mission),
}


def register(commands, benches) -> None:
    """Add ``coalition`` to ``commands`` and ``missions`` and ``coalition`` to ``benches``
    (argparse sub-parser actions of ``skyground`` and ``skyground bench``)."""
    from mission.coalition.bench import add_bench_parser
    from mission.coalition.cli import add_coalition_parser

    missions = benches.add_parser("missions", help="real-time factor of the lift, relays, data-mule and full missions")
    missions.add_argument("--json", action="store_true", help="print JSON only")
    missions.add_argument("--repeats", type=int, default=3,
                          help="alternating runs of the bus and each baseline; medians reported")
    for name, (flag, default, _) in MISSION_BENCHES.items():
        missions.add_argument(flag, type=float, default=default, help=f"simulated seconds per {name} run")
    missions.add_argument("--missions", default=",".join(MISSION_BENCHES),
                          help=f"comma-separated: {', '.join(MISSION_BENCHES)}")
    add_against_arguments(missions)
    missions.set_defaults(handler=_bench_missions)
    add_bench_parser(benches)
    add_coalition_parser(commands)


def _bench_missions(args) -> int:
    chosen = [m.strip() for m in args.missions.split(",") if m.strip()]
    unknown = sorted(set(chosen) - set(MISSION_BENCHES))
    if args.repeats < 1:
        print("skyground bench missions: --repeats must be >= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    for flag, _, _ in MISSION_BENCHES.values():
        if not getattr(args, flag[2:].replace("-", "_")) > 0:
            print(f"skyground bench missions: {flag} must be > 0", file=sys.stderr)
            return EXIT_BAD_INPUT
    if unknown or not chosen:
        print(f"skyground bench missions: unknown mission(s) {', '.join(unknown) or '(none)'}; "
              f"choose from {', '.join(MISSION_BENCHES)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.against:
        return _against(args, chosen)
    report = {}
    for name, (flag, _, run_bench) in MISSION_BENCHES.items():
        if name in chosen:
            report[name] = run_bench(sim_s=getattr(args, flag[2:].replace("-", "_")), repeats=args.repeats)
    print(json.dumps(report, indent=2))
    return EXIT_OK


# what ``--against`` compares of each mission (the lift bench's in-process baseline is the harness)
AGAINST_FIGURES = ("rtf", "in_process_rtf", "ideal_rtf", "baseline_in_process_rtf")


def _against(args, chosen: list[str]) -> int:
    """``--against COMMIT``: each side's ``bench missions --repeats 1``, alternated ``--pairs``
    times (the pairs are the repeats); the reference's own flags where it has them."""
    options = ["--json", "--repeats", "1", "--missions", ",".join(chosen)]
    for name, (flag, _, _) in MISSION_BENCHES.items():
        if name in chosen:
            options += [flag, str(getattr(args, flag[2:].replace("-", "_")))]

    def check(reference: dict) -> None:
        missing = [name for name in chosen if name not in reference]
        if missing:
            raise AgainstError(f"the reference's bench missions does not measure {', '.join(missing)} "
                               f"(it reports {', '.join(reference) or 'nothing'})")

    figures = [f"{name}.{key}" for name in chosen for key in AGAINST_FIGURES]
    return run_against(args, ("bench", "missions"), options, figures, check)
