"""The ``skyground`` command: every package's subcommands under one parser.

Each package adds its subcommands and benchmarks through one function,
``register(commands, benches)`` (:data:`REGISTRATIONS`); the command ends every failure
the packages share with one line and its exit code: 0 success, 1 the run failed (a
participant crashed or hung), 2 bad input (scenario file, option).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys

import bridge.cli_commands
import channel.cli
import mission.cli
import vehicles.cli
from bridge import scenario as scenarios
from bridge.connection import BusError
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED
from bridge.security.certs import CertError
from bridge.stop_signals import STOP_SIGNALS, handling, stopped_while_starting

# the packages' registration functions, in the order their subcommands are listed
REGISTRATIONS = (bridge.cli_commands.register, channel.cli.register, vehicles.cli.register, mission.cli.register)


class _Benches:
    """The sub-parsers of ``skyground bench``, whose parser is added at the first
    benchmark a package registers (so it is listed where that package's commands are)."""

    def __init__(self, commands) -> None:
        self._commands = commands
        self._benches = None

    def add_parser(self, name: str, **kwargs) -> argparse.ArgumentParser:
        if self._benches is None:
            parser = self._commands.add_parser("bench", help="benchmarks with a same-run baseline")
            self._benches = parser.add_subparsers(dest="what", required=True)
        return self._benches.add_parser(name, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    """The ``skyground`` parser with every package's subcommands (:data:`REGISTRATIONS`)."""
    parser = argparse.ArgumentParser(
        prog="skyground",
        description="Lockstep co-simulation of aerial-ground robot teams over zenoh and MAVLink.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    benches = _Benches(commands)
    for register in REGISTRATIONS:
        register(commands, benches)
    return parser


def main(argv: list[str] | None = None) -> int:
    with handling(stopped_while_starting):  # the subcommands' imports: seconds when loaded
        logging.basicConfig(level=os.environ.get("SKYGROUND_LOG", "WARNING"))
        args = build_parser().parse_args(argv)
    args.exits_after = argv is None  # the command (sys.argv), not a call from Python
    try:
        code = args.handler(args)
        sys.stdout.flush()  # a reader gone away shows here, not at the interpreter's exit
        return code
    except BrokenPipeError:
        # standard output's reader went away (`skyground list | head -1`): end quietly, as
        # docs.python.org's "Note on SIGPIPE" does: what is still buffered goes to devnull
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILED
    except (scenarios.ScenarioError, CertError, BusError) as exc:  # bad input; a bus that failed
        print(f"skyground: {exc}", file=sys.stderr)
        return EXIT_FAILED if isinstance(exc, BusError) else EXIT_BAD_INPUT
    finally:
        if args.exits_after:
            # ignored, not left to a Python handler, which the interpreter's finalization
            # resets to the default action (SIGTERM would then kill the exiting command)
            for sig in STOP_SIGNALS:
                signal.signal(sig, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
