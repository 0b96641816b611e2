"""The participant process: :func:`run` one participant, :func:`main` behind ``python -m bridge.runner``;
:func:`joined`, a participant set up and joined for a step loop of its own.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

from bridge.barrier import BarrierMode
from bridge.connection import BusError, ConnectionOptions, open_session
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.modules import ModuleNotFound, load_participant_module
from bridge.params import ParamError
from bridge.parent_death import die_with_parent
from bridge.participant import Mounted, create_context
from bridge.runner.config import BadParameters, RunAborted, RunnerConfig
from bridge.runner.link import ClockLink, TermRequest, join
from bridge.runner.mirror import Mirror
from bridge.runner.one_hop_loop import OneHopLoop
from bridge.runner.step import StepTail
from bridge.runner.tick_loop import follow_ticks
from bridge.schemas.keys import RunKeys
from bridge.security.certs import CertError, verify
from bridge.security.tls import check_endpoints

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Joined:
    """A participant of a run, joined: what its step loop drives (:func:`joined`)."""

    participant: Mounted
    link: ClockLink
    tail: StepTail


@contextlib.contextmanager
def joined(config: RunnerConfig, term: TermRequest | None = None,
           clock_handler: object | None = None) -> Iterator[Joined]:
    """Load, create and join the participant of ``config``; leave and close it on exit.

    ``clock_handler``: the zenoh handler of its clock subscriber (default: zenoh's FIFO),
    :class:`~bridge.runner.link.ClockLink`.

    Raises
    ------
    BadParameters
        The module is not found or refused its parameters.
    RunAborted
        The coordinator refused it or did not answer.
    """
    keys = RunKeys(config.run_id)
    try:
        module = load_participant_module(config.module, config.module_dir)
    except ModuleNotFound as exc:  # its folder is not on this host, or changed since the check
        raise BadParameters(str(exc)) from None
    try:
        context = create_context(module, config.name, config.params, seed=config.seed,
                                 step_us=config.step_us, out_dir=Path(config.out_dir),
                                 scenario=config.scenario, participants=config.participants,
                                 plot_format=config.plot_format)
    except ParamError as exc:
        raise BadParameters(f"parameter {exc}") from exc
    with open_session(ConnectionOptions.from_json(config.connection)) as session:
        try:
            participant = Mounted(module, context)
        except (ValueError, TypeError, KeyError, OSError) as exc:
            raise BadParameters(f"cannot start with these parameters: {exc}") from exc
        try:
            link = ClockLink(session, keys, config, term, clock_handler)
            from bridge.recording import RunTap  # only the participant that taps the run loads it

            recorder = (RunTap(Path(config.out_dir), config.record, config.view_port, config.epoch_us)
                        if config.record or config.view_port else None)
            try:
                tail = StepTail(participant, Mirror(session, keys) if config.mirror_data else None, recorder)
                join(session, keys, config, participant.publishes, participant.subscribes)
                yield Joined(participant, link, tail)
            finally:
                link.close()
                if recorder is not None:
                    recorder.close()  # a failed run's recording up to where it stopped
        finally:
            participant.close()


def run(config: RunnerConfig, term: TermRequest | None = None) -> int:
    """Take part in a run until the stop tick; return the exit code (``term``: the handler
    of this process's stop signals, :class:`~bridge.runner.link.TermRequest`)."""
    with joined(config, term) as part:
        if config.barrier is BarrierMode.ONE_HOP:
            OneHopLoop(config, RunKeys(config.run_id), part.link, part.tail).run()
        else:
            follow_ticks(config, part.link, part.tail)
    return EXIT_OK


def _with_certificates(config: RunnerConfig, folder: str | None) -> RunnerConfig:
    """``config`` presenting this participant's certificate from ``folder`` (``--tls``; by
    default the folder the launcher named), checked before joining."""
    tls = config.connection.get("tls") or {}
    folder = folder or tls.get("dir")
    if not folder:
        raise CertError("--tls: the run is not a secure one and no certificate folder was given")
    verify(Path(folder), config.name)
    options = ConnectionOptions.from_json(config.connection)
    if options.tls is None:  # --tls on a plain run's config: the plain bus would refuse it anyway
        raise CertError("--tls: this run's coordinator does not use TLS")
    check_endpoints(options.connect, "--connect")
    options = replace(options, tls={"dir": str(Path(folder).resolve()), "name": config.name})
    return replace(config, connection=options.to_json())


def _die_with_parent() -> None:
    """Ask Linux to SIGTERM us when the launcher dies, so no participant is orphaned.

    The launcher already asked, race-free, before this process imported anything
    (bridge.parent_death's command); this covers a runner started another way.
    """
    die_with_parent(signal.SIGTERM)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bridge.runner",
        description="One participant process: join the bus, follow the clock, report, exit. "
        "Its RunnerConfig comes as JSON on standard input (the launcher) or from --config.",
    )
    parser.add_argument("--config", help="RunnerConfig JSON file (default: standard input)")
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="join through this endpoint instead of the one in the config (another host)",
    )
    parser.add_argument("--out-dir", help="write outputs here instead of the config's out_dir")
    parser.add_argument("--tls", metavar="DIR",
                        help="certificate folder on this host (a secure run: ca.crt, <name>.crt, <name>.key)")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=os.environ.get("SKYGROUND_LOG", "WARNING"),
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )
    _die_with_parent()
    # The launcher, not the terminal, decides when to stop; SIGTERM and SIGHUP let this
    # participant take part in the launcher's stop, then leave (TermRequest)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    term = TermRequest()
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, term)
    text = Path(args.config).read_text() if args.config else sys.stdin.read()
    config = RunnerConfig.from_json(text)
    if args.connect:
        # keep the run's mode: peer to a remote coordinator, client behind a router
        options = replace(
            ConnectionOptions.from_json(config.connection), connect=tuple(args.connect), listen=()
        )
        config = replace(config, connection=options.to_json())
    if args.tls or config.connection.get("tls"):
        try:
            config = _with_certificates(config, args.tls)
        except CertError as exc:
            print(f"skyground participant {config.name}: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.out_dir:
        Path(args.out_dir).mkdir(parents=True, exist_ok=True)
        config = replace(config, out_dir=str(Path(args.out_dir).resolve()))
    try:
        return run(config, term)
    except (RunAborted, BusError) as exc:
        print(f"skyground participant {config.name}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BadParameters as exc:
        print(f"skyground participant {config.name}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:
        traceback.print_exc()
        print(f"skyground participant {config.name}: crashed: {exc!r}", file=sys.stderr)
        return EXIT_FAILED
