"""``skyground run``: run a scenario on the multi-process bus or in process, or describe it.

Exit codes: 0 success, 1 the run failed (a participant crashed or hung), 2 bad input
(scenario file, option).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from bridge import scenario as scenarios
from bridge.connection import add_connection_arguments
from bridge.describe import describe_scenario
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.figure_files import DEFAULT_PLOT_FORMAT, add_plot_format_argument
from bridge.launcher import LaunchOptions, ProgressBar, ProgressLines, default_out_dir, launch
from bridge.local_bus import LocalBus, StopSignal
from bridge.recording import DEFAULT_VIEW_PORT, RECORD_FORMATS, VIEW_HOST
from bridge.stop_signals import STOP_SIGNALS, handling
from bridge.run_result import run_result
from bridge.summary import format_rtf


def _positive_float(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text}: must be >= 0")
    return value


def _port(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text}: a TCP port is 1-65535")
    return value


def add_run_parser(subparsers) -> None:
    """Add ``run`` to the sub-parser action of ``skyground``."""
    parser = subparsers.add_parser("run", help="run a scenario", description="Run a scenario.")
    parser.add_argument("scenario", help="bundled scenario name (see `skyground list`) or TOML file")
    parser.add_argument("--seed", type=int, help="override the scenario seed")
    parser.add_argument("--out", type=Path, help="output folder (default runs/<scenario>-<stamp>)")
    parser.add_argument("--rtf", type=_positive_float, help="real-time factor; 0 = as fast as possible")
    parser.add_argument("--duration", type=_positive_float, help="simulated seconds to run")
    parser.add_argument(
        "--set",
        dest="assignments",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field (seed, bus.timeout_s, <participant>.<param>, ...)",
    )
    parser.add_argument(
        "--external",
        action="append",
        default=[],
        metavar="NAME",
        help="do not start participant NAME here; wait for it to join (another host)",
    )
    parser.add_argument("--record", choices=RECORD_FORMATS,
                        help="also record every bus message and Foxglove views into <out>/run.mcap")
    parser.add_argument("--view", type=_port, nargs="?", const=DEFAULT_VIEW_PORT, metavar="PORT",
                        help="serve the run live to Foxglove over its WebSocket protocol on "
                        f"ws://localhost:PORT (default {DEFAULT_VIEW_PORT}); paced to real time unless --rtf "
                        "or the scenario sets a pace")
    parser.add_argument("--tlog-epoch", choices=("fixed", "wall"), default="fixed",
                        help="Unix time of sim time 0 in the vehicles' .tlog and MAVLink time stamps: "
                        "fixed (2024-01-01, default, same bytes every run) or wall (now; needs --rtf 1, "
                        "so a ground tool's own log lines up)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--in-process",
        action="store_true",
        help="step every participant in this one process (same delivery rule and outputs as the "
        "multi-process bus; for sweeps and debugging with breakpoints; no ground tools or observers)",
    )
    parser.add_argument(
        "--describe",
        action="store_true",
        help="print every participant's parameters (value, unit, default, range) and exit",
    )
    add_plot_format_argument(parser)
    add_connection_arguments(parser)
    parser.add_argument("--tls", type=Path, metavar="DIR",
                        help="secure run: TLS with mutual authentication and access control, with the "
                        "certificates of DIR (`skyground certs init`); every endpoint tls/...")
    parser.set_defaults(handler=_run)


def _run(args) -> int:
    # a stop signal while the scenario is still being read and checked: nothing has run.
    # Each bus puts its own handler in place before it writes anything (and the launcher
    # puts this one back, turned off, when its run is over). They are undone on return,
    # except in the skyground command itself, which ignores stop signals from there on
    # (main): a late one (a second SIGTERM) must not kill it on its way out.
    before_run = _BeforeRun()
    try:
        with handling(before_run, restore=not args.exits_after):
            return _run_scenario(args, before_run)
    except StopSignal as exc:
        print(f"skyground: stopped by {exc.signal_name} before the run started", file=sys.stderr)
        return EXIT_FAILED


class _BeforeRun:
    """The stop signals' handler until a bus takes over: raise :class:`StopSignal` (one
    line, exit 1), or, once ``armed`` is off, nothing (the run that took over is over)."""

    def __init__(self) -> None:
        self.armed = True

    def __call__(self, signum, frame) -> None:
        if self.armed:
            raise StopSignal(signal.Signals(signum).name)


def _run_scenario(args, before_run: _BeforeRun) -> int:
    assignments = list(args.assignments)
    for flag, key in ((args.seed, "seed"), (args.rtf, "rtf"), (args.duration, "duration_s")):
        if flag is not None:
            assignments.append(f"{key}={flag}")
    scenario = scenarios.apply_overrides(scenarios.load(args.scenario), assignments)
    # a live view plays in real time unless --rtf (or the scenario) sets a pace; the pace is
    # the command's, not the scenario's: scenario.toml keeps its bytes
    pace_rtf = 1.0 if args.view and args.rtf is None and scenario.rtf == 0 else None
    if args.tlog_epoch == "wall":
        scenario = _wall_clock_epoch(scenario, scenario.rtf if pace_rtf is None else pace_rtf)
    scenario = scenarios.mark_external(scenario, args.external)
    if args.describe:
        print(describe_scenario(scenario))
        return EXIT_OK
    out_dir = args.out or default_out_dir(scenario)
    if out_dir.exists() and any(out_dir.iterdir()):
        print(f"skyground: {out_dir}: output folder exists and is not empty", file=sys.stderr)
        return EXIT_BAD_INPUT
    for line in _udp_endpoints(scenario):
        print(line, flush=True)
    if args.in_process and args.tls:
        print("skyground: --tls: an in-process run has no bus to secure; drop one of the two", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.view:
        problem = _port_taken(args.view)
        if problem:
            print(f"skyground: --view {args.view}: {problem}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"live view: ws://localhost:{args.view} (Foxglove: Open connection, Foxglove WebSocket)", flush=True)
    if args.in_process:
        return _run_in_process(scenario, out_dir, _progress(args), args.record or "", args.view or 0, pace_rtf,
                               args.plot_format)
    options = LaunchOptions(
        out_dir=out_dir,
        connect=tuple(args.connect),
        listen=tuple(args.listen),
        progress=_progress(args) == "bar",
        progress_lines=_progress(args) == "lines",
        record=args.record or "",
        view_port=args.view or 0,
        pace_rtf=pace_rtf,
        tls=args.tls,
        plot_format=args.plot_format,
    )
    before_run.armed = False  # the launcher handles every stop signal from here on
    outcome = launch(scenario, options)
    if outcome.error:
        print(f"skyground: run failed: {outcome.error}", file=sys.stderr)
        print(f"skyground: outputs so far in {out_dir}", file=sys.stderr)
    else:
        print(_run_line(out_dir, outcome.summary, ""))
    return outcome.exit_code


def _port_taken(port: int) -> str:
    """Why the live view cannot listen on ``port`` of the loopback interface, or ``""``."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds it
        try:
            probe.bind((VIEW_HOST, port))
        except OSError as exc:
            return f"cannot listen on {VIEW_HOST}:{port}: {exc.strerror}"
    return ""


def _udp_endpoints(scenario) -> list[str]:
    """Where ground tools connect, for every ``bridge.mavlink_udp`` participant (gcs-demo)."""
    lines = []
    parsed = scenarios.check_parameters(scenario)
    for spec in scenario.participants:
        if spec.module != "bridge.mavlink_udp":
            continue
        p = parsed[spec.name]
        for i, sysid in enumerate(p.vehicles):
            lines.append(f"{spec.name}: vehicle {sysid}: GCS link udp {p.bind}:{p.gcs_local_port + i} -> "
                         f"{p.remote_host}:{p.gcs_remote_port} (QGroundControl, MAVProxy), API link udp "
                         f"{p.bind}:{p.api_local_port + i} -> {p.remote_host}:{p.api_remote_port + i} (MAVSDK)")
    return lines


def _wall_clock_epoch(scenario, rtf: float):
    """``scenario`` with every MAVLink vehicle's ``mavlink.epoch_us`` set to now.

    It is an override like ``--set``, so ``scenario.toml`` keeps it and a rerun gives the
    same bytes. Only paced real-time runs (``rtf`` 1) have a wall clock for sim time to match.
    """
    import dataclasses
    import time

    from bridge.modules import load_participant_module
    from bridge.params import params_class

    if rtf != 1:
        raise scenarios.ScenarioError(f"--tlog-epoch wall: needs --rtf 1 (the run's rtf is {rtf:g})")
    now_us = time.time_ns() // 1000
    names = [spec.name for spec in scenario.participants if "mavlink" in {
        f.name for f in dataclasses.fields(params_class(load_participant_module(spec.module, spec.module_dir)))}]
    if not names:
        raise scenarios.ScenarioError("--tlog-epoch wall: the scenario has no MAVLink vehicle")
    return scenarios.apply_overrides(scenario, [f"{name}.mavlink.epoch_us={now_us}" for name in names])


def _run_line(out_dir: Path, s: dict, bus: str) -> str:
    """The one line a finished run prints: folder, steps, and how it stopped."""
    stop = f", stopped by {s['stopped_by']}" if s.get("stopped_by") else ""
    line = f"{out_dir}  ({s['steps']} steps, {s['sim_time_s']:g} s simulated, rtf {format_rtf(s['rtf'])}{bus}{stop})"
    return f"{line}: {run_result(s)}"


def _progress(args) -> str:
    """``"bar"`` on a terminal, ``"lines"`` (one every 10 s) into a log, ``""`` with --no-progress."""
    if args.no_progress:
        return ""
    return "bar" if sys.stderr.isatty() else "lines"


def _run_in_process(scenario, out_dir: Path, progress: str, record: str = "", view_port: int = 0,
                    pace_rtf: float | None = None, plot_format: str = DEFAULT_PLOT_FORMAT) -> int:
    bar = ProgressBar(scenario) if progress == "bar" else ProgressLines(scenario) if progress else None
    bus = LocalBus(scenario, out_dir, record, view_port, pace_rtf, plot_format)
    # Ctrl-C, SIGTERM and SIGHUP stop the run at a step boundary (LocalBus.stop_signal),
    # also when this process inherited SIGINT ignored, as a background job of a
    # non-interactive shell does; it stays in place until the command returns (_run)
    for sig in STOP_SIGNALS:
        signal.signal(sig, bus.stop_signal)
    outcome = None
    try:
        outcome = bus.run(bar)
    finally:
        if bar:
            bar.close(outcome.summary if outcome else None)
    if outcome.error:
        print(f"skyground: run failed: {outcome.error}", file=sys.stderr)
        print(f"skyground: outputs so far in {out_dir}", file=sys.stderr)
        return EXIT_FAILED
    print(_run_line(out_dir, outcome.summary, ", in-process"))
    return EXIT_OK if outcome.summary["completed"] else EXIT_FAILED
