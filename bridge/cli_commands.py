"""The bus floor's subcommands of ``skyground``: run, list, show, trials, certs, router, bench bus.

:func:`register` adds them (``skyground.cli`` collects it with the other packages');
``run`` is :mod:`bridge.run_command`. Exit codes: 0 success, 1 failed, 2 bad input.
"""

from __future__ import annotations

import json
import sys

from bridge import scenario as scenarios
from bridge.exit_codes import EXIT_OK
from bridge.run_command import add_run_parser


def _add_list(subparsers) -> None:
    parser = subparsers.add_parser("list", help="list the bundled scenarios")
    parser.set_defaults(handler=_list)


def _list(args) -> int:
    import tomllib

    for name, path in scenarios.bundled_scenarios().items():
        try:
            description = tomllib.loads(path.read_text()).get("description", "")
        except tomllib.TOMLDecodeError:
            description = "(unreadable)"
        print(f"{name}\t{description}")
    return EXIT_OK


def _add_show(subparsers) -> None:
    parser = subparsers.add_parser("show", help="print a bundled scenario's TOML (to copy and edit)")
    parser.add_argument("scenario", help="bundled scenario name (see `skyground list`) or TOML file")
    parser.set_defaults(handler=_show)


def _show(args) -> int:
    path = scenarios.resolve(args.scenario)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise scenarios.ScenarioError(f"{path}: cannot read: {exc}") from None
    sys.stdout.write(text)
    return EXIT_OK


def _add_bench_bus(benches) -> None:
    bus = benches.add_parser("bus", help="bus step rate beside a raw zenoh tick/ack loop")
    bus.add_argument("--json", action="store_true", help="print JSON only")
    bus.add_argument("--steps", type=int, default=10000,
                     help="steps per measurement (a sustained rate: 2000-step samples catch "
                     "the raw loop's short fast episodes on a shared VM)")
    bus.add_argument("--counts", default="1,2,4,8", help="participant counts")
    bus.add_argument("--repeats", type=int, default=5, help="alternating repeats; best kept")
    bus.add_argument("--tls", action="store_true",
                     help="also the bus of a secure run (TLS, access control) and the plain tick barrier")
    bus.set_defaults(handler=_bench_bus)


def _bench_bus(args) -> int:
    from bridge.bench_bus import run_bench

    counts = [int(c) for c in args.counts.split(",")]
    report = run_bench(counts, args.steps, args.repeats, tls=args.tls)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{'n':>3} {'bus steps/s':>12} {'raw steps/s':>12} {'ratio':>6} {'median ratio':>13}")
        for n, row in report["counts"].items():
            print(f"{n:>3} {row['bus_steps_per_s']:>12.0f} {row['raw_steps_per_s']:>12.0f} {row['ratio']:>6.2f}"
                  f" {row['median_ratio']:>13.2f}")
            if "tls_steps_per_s" in row:
                print(f"    tls {row['tls_steps_per_s']:.0f} steps/s: {row['tls_ratio']:.2f} of the bus, "
                      f"{row['tls_tick_ratio']:.2f} of the plain tick barrier ({row['plain_tick_steps_per_s']:.0f})")
    return EXIT_OK


def _add_trials(subparsers) -> None:
    from bridge.trials_cli import add_trials_parser

    add_trials_parser(subparsers)


def _add_certs(subparsers) -> None:
    from bridge.security.cli import add_certs_parser

    add_certs_parser(subparsers)


def _add_router(subparsers) -> None:
    from bridge.router import add_router_parser

    add_router_parser(subparsers)


def register(commands, benches) -> None:
    """Add run, list, show, trials, certs and router to ``commands`` and ``bus`` to ``benches``
    (argparse sub-parser actions of ``skyground`` and ``skyground bench``)."""
    add_run_parser(commands)
    _add_list(commands)
    _add_show(commands)
    _add_bench_bus(benches)
    _add_trials(commands)
    _add_certs(commands)
    _add_router(commands)
