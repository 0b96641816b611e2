"""``skyground fmu check``: validate an FMU (fmpy) and list its variables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_OK


def add_check_parser(fmu_commands) -> None:
    """Add ``check`` to the sub-parser action of ``skyground fmu``."""
    check = fmu_commands.add_parser("check", help="validate an FMU's modelDescription (fmpy) and list its variables")
    check.add_argument("fmu", type=Path)
    check.set_defaults(handler=_check)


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
