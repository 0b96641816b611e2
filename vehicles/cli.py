"""The vehicles' subcommands of ``skyground``: fmu build|check, bench vehicles.

:func:`register` adds them (``skyground.cli`` collects it with the other packages).
``fmu check`` is the bus floor's (:mod:`bridge.fmu.cli`); ``fmu build`` packs these
vehicles (:mod:`vehicles.fmu.build`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridge.bench_against import add_against_arguments, run_against
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.fmu.cli import add_check_parser


MAX_VEHICLES = 254  # MAVLink system ids 1..254: the benchmark's pilot is 255 (vehicles.bench)


def register(commands, benches) -> None:
    """Add ``fmu`` to ``commands`` and ``vehicles`` to ``benches`` (argparse sub-parser
    actions of ``skyground`` and ``skyground bench``)."""
    parser = commands.add_parser("fmu", help="FMI: build the vehicles as FMUs, inspect an FMU",
                                 description="FMI 2.0 co-simulation FMUs (docs/fmi.md).")
    fmu_commands = parser.add_subparsers(dest="fmu_command", required=True)
    build = fmu_commands.add_parser("build", help="build a vehicle as an FMI 2.0 co-simulation FMU (pythonfmu)")
    build.add_argument("vehicle", choices=("quadrotor", "rover"))
    build.add_argument("-o", "--out", type=Path, default=Path("."), help="output folder (default .)")
    build.set_defaults(handler=_build)
    add_check_parser(fmu_commands)
    bench = benches.add_parser("vehicles", help="sim-s per wall-s for 1, 10, 50 and 200 quadrotors")
    bench.add_argument("--json", action="store_true", help="print JSON only")
    bench.add_argument("--counts", default="1,10,50,200", help="quadrotor counts, 1 to 254 (default 1,10,50,200)")
    bench.add_argument("--sim-s", type=float, default=10.0, help="simulated seconds per run")
    add_against_arguments(bench)
    bench.set_defaults(handler=_bench_vehicles)


def _build(args: argparse.Namespace) -> int:
    from vehicles.fmu.build import BuildError, build_vehicle

    try:
        path = build_vehicle(args.vehicle, args.out)
    except BuildError as exc:
        print(f"skyground: fmu build {args.vehicle}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # pythonfmu's own failures: one line, not a traceback
        print(f"skyground: fmu build {args.vehicle}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(path)
    return EXIT_OK


def _bench_vehicles(args: argparse.Namespace) -> int:
    try:
        counts = tuple(int(c) for c in args.counts.split(","))
    except ValueError:
        counts = ()
    if not counts or not all(1 <= n <= MAX_VEHICLES for n in counts) or not args.sim_s > 0:
        print(f"skyground bench vehicles: need --counts of 1 to {MAX_VEHICLES} (comma-separated) "
              "and --sim-s > 0", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.against:
        figures = [f"counts.{n}.{key}" for n in counts
                   for key in ("bus_rtf", "inprocess_rtf", "physics_ms_per_step")]
        return run_against(args, ("bench", "vehicles"),
                           ("--json", "--counts", args.counts, "--sim-s", str(args.sim_s)), figures)
    from vehicles.bench import run_bench

    print(json.dumps(run_bench(counts, sim_s=args.sim_s), indent=2))
    return EXIT_OK
