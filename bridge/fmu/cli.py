"""``skyground fmu``: build the vehicles as FMUs, check an FMU."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK


def add_fmu_parser(subparsers) -> None:
    parser = subparsers.add_parser("fmu", help="FMI: build the vehicles as FMUs, inspect an FMU",
                                   description="FMI 2.0 co-simulation FMUs (docs/fmi.md).")
    commands = parser.add_subparsers(dest="fmu_command", required=True)
    build = commands.add_parser("build", help="build a vehicle as an FMI 2.0 co-simulation FMU (pythonfmu)")
    build.add_argument("vehicle", choices=("quadrotor", "rover"))
    build.add_argument("-o", "--out", type=Path, default=Path("."), help="output folder (default .)")
    build.set_defaults(handler=_build)
    check = commands.add_parser("check", help="validate an FMU's modelDescription (fmpy) and list its variables")
    check.add_argument("fmu", type=Path)
    check.set_defaults(handler=_check)


def _build(args: argparse.Namespace) -> int:
    from bridge.fmu.build import BuildError, build_vehicle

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


def _check(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    from bridge.fmu.description import FmuFileError, check_binary, read_description

    try:
        description = read_description(args.fmu, binary=False)
    except FmuFileError as exc:
        print(f"skyground: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    problems = validate_fmu(str(args.fmu))
    try:  # an FMU for another platform still lists its variables
        check_binary(args.fmu, description, f"FMU {str(args.fmu)!r}")
    except FmuFileError as exc:
        problems.append(str(exc).removeprefix(f"FMU {str(args.fmu)!r}: "))
    for problem in problems:
        print(f"skyground: {args.fmu}: {problem}", file=sys.stderr)
    for var in description.modelVariables:
        unit = var.unit or (var.declaredType.unit if var.declaredType is not None else None) or ""
        print(f"{var.name}\t{var.causality}\t{var.type}\t{unit}")
    return EXIT_BAD_INPUT if problems else EXIT_OK
