"""One participant process: join the bus, follow the ticks, report, exit.

Started by the launcher as ``python -m bridge.runner`` with its :class:`RunnerConfig` as
JSON on standard input, or by hand on another host with ``--config FILE``.
"""

from __future__ import annotations

import argparse
import ctypes
import importlib
import json
import logging
import os
import signal
import socket
import sys
import threading
import time
import traceback
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import zenoh

from bridge.connection import ConnectionOptions, direct, open_session
from bridge.params import ParamError
from bridge.participant import Mounted, ParticipantContext, StepInfo, SummaryError, create_context
from bridge.schemas.clock import (
    CHECKPOINT_STEPS,
    RUNNER_SUMMARY_KEY,
    JoinReply,
    JoinRequest,
    SchemaError,
    TickKind,
    as_answer,
    block_messages,
    decode_done,
    decode_tick,
    encode_done,
    encode_tick,
)
from bridge.schemas.keys import RunKeys

log = logging.getLogger(__name__)

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


class RunAborted(RuntimeError):
    """The run cannot go on for this participant (coordinator gone, refused, bad tick)."""


class BadParameters(ValueError):
    """The participant refused its scenario parameters."""


@dataclass(frozen=True)
class RunnerConfig:
    """Everything a participant process needs, handed over as JSON."""

    run_id: str
    name: str
    module: str
    params: dict
    seed: int
    step_us: int
    out_dir: str
    scenario: str
    participants: tuple[str, ...]
    connection: dict
    timeout_s: float = 10.0
    join_timeout_s: float = 30.0
    mirror_data: bool = True
    # "tick": wait for the coordinator's tick every step; "fanout": also read the other
    # participants' dones and start a step on them when granted (docs/bus.md)
    barrier: str = "tick"

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> RunnerConfig:
        raw = json.loads(text)
        raw["participants"] = tuple(raw["participants"])
        return cls(**raw)


def _die_with_parent() -> None:
    """Ask Linux to SIGTERM us when the launcher dies, so no participant is orphaned."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGTERM)
    except OSError:
        log.debug("prctl unavailable; relying on the tick timeout")


def _join(session: zenoh.Session, keys: RunKeys, request: JoinRequest, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    payload = request.encode()
    while time.monotonic() < deadline:
        for reply in session.get(keys.join, payload=payload, timeout=1.0):
            if reply.ok is None:
                continue
            answer = JoinReply.decode(reply.ok.payload.to_bytes())
            if not answer.accepted:
                raise RunAborted(f"coordinator refused {request.name!r}: {answer.reason}")
            return
        time.sleep(0.05)
    raise RunAborted(f"no coordinator answered within {timeout_s:.0f} s on {keys.join}")


class _Mirror:
    """Best-effort copy of data messages on their own keys for read-only observers.

    Puts happen only while someone matches and use congestion control DROP, so observers
    can never slow the clock. Who matches is tracked by zenoh matching listeners, so a step
    with no observer costs one membership test per message.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys) -> None:
        self._session = session
        self._keys = keys
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._listeners: list = []
        self._matching: set[str] = set()  # keys with an observer now (updated by zenoh)

    def _declare(self, key: str) -> zenoh.Publisher:
        publisher = self._session.declare_publisher(
            self._keys.data(key), congestion_control=zenoh.CongestionControl.DROP
        )
        self._publishers[key] = publisher

        def on_matching(status, key=key) -> None:
            if status.matching:
                self._matching.add(key)
            else:
                self._matching.discard(key)

        self._listeners.append(publisher.declare_matching_listener(direct(on_matching)))
        if publisher.matching_status.matching:
            self._matching.add(key)
        return publisher

    def put(self, outbox: list[tuple[int, str, bytes]]) -> None:
        publishers = self._publishers
        matching = self._matching
        for _, key, payload in outbox:
            publisher = publishers.get(key)
            if publisher is None:
                publisher = self._declare(key)
            if key in matching:
                publisher.put(payload)


def run(config: RunnerConfig) -> int:
    """Take part in a run until the stop tick; return the exit code."""
    keys = RunKeys(config.run_id)
    module = importlib.import_module(config.module)
    try:
        context = create_context(module, config.name, config.params, seed=config.seed,
                                 step_us=config.step_us, out_dir=Path(config.out_dir),
                                 scenario=config.scenario, participants=config.participants)
    except ParamError as exc:
        raise BadParameters(f"parameter {exc}") from exc
    with open_session(ConnectionOptions.from_json(config.connection)) as session:
        try:
            participant = Mounted(module, context)
        except (ValueError, TypeError, KeyError, OSError) as exc:
            raise BadParameters(f"cannot start with these parameters: {exc}") from exc
        try:
            publishes, subscribes = participant.publishes, participant.subscribes
            _token = session.liveliness().declare_token(keys.alive(config.name))
            # ticks are read from zenoh's FIFO in this thread; a poker wakes it every
            # POKE_S with an empty session-local sample so timeouts and SIGTERM still work
            fanout = config.barrier == "fanout"
            ticks = session.declare_subscriber(keys.tick_and_peers if fanout else keys.tick)
            poker = _Poker(session, keys.tick)
            done_pub = session.declare_publisher(
                keys.done(config.name),
                congestion_control=zenoh.CongestionControl.BLOCK,
                express=True,
            )
            peer_pub = session.declare_publisher(
                keys.peer_done(config.name),
                congestion_control=zenoh.CongestionControl.BLOCK,
                express=True,
            ) if fanout else None
            mirror = _Mirror(session, keys) if config.mirror_data else None
            request = JoinRequest(config.name, publishes, subscribes, os.getpid(), socket.gethostname())
            _join(session, keys, request, config.join_timeout_s)
            try:
                if fanout:
                    _follow_fanout(config, keys, participant, context, ticks, done_pub, peer_pub, mirror)
                else:
                    _follow_ticks(config, participant, context, ticks, done_pub, mirror)
            finally:
                poker.stop()
        finally:
            participant.close()
    return EXIT_OK


POKE_S = 0.2


class _Poker:
    """Puts an empty session-local sample on ``key`` every :data:`POKE_S`."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self._session = session
        self._key = key
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tick-poker", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stopped.wait(POKE_S):
            try:
                self._session.put(self._key, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL)
            except zenoh.ZError:
                return

    def stop(self) -> None:
        self._stopped.set()
        self._thread.join(1.0)


class _Silence:
    """Gives up when no clock message came between two pokes for too long.

    The first wait (for tick 0, while everyone joins) is ``join_timeout_s``, later ones
    ``timeout_s``. Called on the poker's visits only, so the clock is not read per step.
    """

    def __init__(self, config: RunnerConfig, what: str) -> None:
        self.wait_s = config.join_timeout_s
        self.timeout_s = config.timeout_s
        self.what = what
        self.seen = 0
        self.since = time.monotonic()

    def check(self, n_seen: int, expected: int) -> None:
        now = time.monotonic()
        if n_seen != self.seen:
            self.seen, self.since = n_seen, now
            self.wait_s = self.timeout_s
        elif now - self.since > self.wait_s:
            raise RunAborted(
                f"no {self.what} for {self.wait_s:.0f} s while waiting for step {expected}: "
                "coordinator gone"
            )


def _finish(participant, context: ParticipantContext, info: StepInfo, inbox, put, cpu: dict) -> None:
    """Answer the stop tick: the summary, the last deferred work, the final done."""
    try:
        summary = participant.finish(info, inbox)
    except SummaryError as exc:
        raise RunAborted(str(exc)) from exc
    context.run_deferred()
    n, block, _ = context.take_outbox()
    summary[RUNNER_SUMMARY_KEY] = {"cpu": cpu}
    put(encode_done(info.step, n, block, final=True, summary=summary))


def _cpu_report(steps: int, step_ns: int, deferred_ns: int) -> dict:
    """The participant's own CPU per step, us (thread CPU time of this process's main thread).

    ``step_us`` is its ``step`` call, the work on the critical path; ``deferred_us`` what it
    deferred until after its done (file output). The bus's own work is in neither.
    """
    per_step = 1e-3 / steps if steps else 0.0
    return {"steps": steps, "step_us": round(step_ns * per_step, 1),
            "deferred_us": round(deferred_ns * per_step, 1)}


def _follow_ticks(config, participant, context, ticks, done_pub, mirror) -> None:
    """Answer every tick with a done until the stop tick.

    This loop runs once per step in every participant, and on two shared cores every
    bytecode of it costs throughput (perf: with one no-op participant the interpreter
    took ~2x the CPU per step of the raw tick/ack peer's). So methods are bound once, the
    clock is not read per tick (the poker's visits count the ticks seen since the previous
    one instead), and the tick of a step without messages is recognised by comparing
    bytes with the one expected next, encoded while waiting for it.
    """
    expected = 0
    last_done: bytes | None = None
    silence = _Silence(config, "tick")
    step_us = config.step_us
    recv = ticks.recv
    put = done_pub.put
    step_participant = participant.step
    take_outbox = context.take_outbox
    run_deferred = context.run_deferred
    step_kind, stop_kind = TickKind.STEP, TickKind.STOP  # member lookups cost ~70 ns each
    # the tick, step info and done of step `expected` when nobody publishes, prepared
    # while waiting for it
    quiet_tick = encode_tick(0, 0, step_kind, [])
    quiet_info = StepInfo(0, 0, step_us)
    quiet_done = encode_done(0, 0, b"")
    n_ticks = 0  # ticks received
    cpu = time.thread_time_ns
    step_ns = deferred_ns = 0  # this thread's CPU in the participant's step, deferred work
    while True:
        raw = recv().payload.to_bytes()
        if raw == quiet_tick:
            t0 = cpu()
            step_participant(quiet_info, [])
            step_ns += cpu() - t0
        elif not raw:  # the poker: only check the clock
            silence.check(n_ticks, expected)
            continue
        else:
            try:
                step, t_us, kind, blocks = decode_tick(raw)
                inbox = block_messages(blocks) if blocks else []
            except SchemaError as exc:
                raise RunAborted(f"bad tick: {exc}") from exc
            if step != expected:
                if step > expected:
                    raise RunAborted(f"tick {step} arrived while expecting {expected}")
                if last_done is not None and step == expected - 1:
                    put(last_done)  # the coordinator missed our done: say it again
                n_ticks += 1
                continue
            info = StepInfo(step, t_us, step_us)
            if kind == stop_kind:
                _finish(participant, context, info, inbox, put, _cpu_report(expected, step_ns, deferred_ns))
                return
            t0 = cpu()
            step_participant(info, inbox)
            step_ns += cpu() - t0
        n, block, outbox = take_outbox()
        last_done = encode_done(expected, n, block) if n else quiet_done
        put(last_done)
        n_ticks += 1
        if outbox and mirror is not None:
            mirror.put(outbox)
        t0 = cpu()
        run_deferred()  # the participant's file output, off the critical path
        deferred_ns += cpu() - t0
        expected += 1
        quiet_tick = encode_tick(expected, expected * step_us, step_kind, [])
        quiet_info = StepInfo(expected, expected * step_us, step_us)
        quiet_done = encode_done(expected, 0, b"")


TEST_DEAFNESS_ENV = "SKYGROUND_TEST_DEAF"


def _test_deafness(me: str) -> tuple[str | None, int]:
    """A test hook: ``SKYGROUND_TEST_DEAF=<listener>:<peer>:<step>`` makes ``listener``
    ignore ``peer``'s dones from ``step`` on, as if the link between them had failed, so
    that the tests can watch the one-hop barrier fall back to ticks. Unset: (None, 0)."""
    spec = os.environ.get(TEST_DEAFNESS_ENV, "")
    listener, _, rest = spec.partition(":")
    peer, _, step = rest.partition(":")
    if listener != me or not peer or not step.isdigit():
        return None, 0
    return peer, int(step)


def _follow_fanout(config, keys, participant, context, clock, done_pub, peer_pub, mirror) -> None:
    """Take part under the one-hop barrier until the stop tick (docs/bus.md).

    Reads ticks and the other participants' dones from one FIFO. Step ``k`` starts on
    tick ``k``, or, when ``k`` is below the horizon the coordinator granted, as soon as
    every other participant's done ``k-1`` is in: the inbox is then built from those dones
    and this participant's own block exactly as the coordinator builds tick ``k`` (senders
    sorted by name, each in publication order), so both ways deliver the same messages.
    A peer cannot get more than one step ahead (it needs this participant's done too), so
    two slots hold the dones: of the step before and of the current one.

    Every done goes to the peers. The coordinator gets every done until the first grant,
    after a tick and after a ``REPORT`` request; under a grant only every
    ``CHECKPOINT_STEPS``-th and the one before the horizon (without peers: every done).
    A ``REPORT`` request is answered with the last two dones, the newer one marked.
    """
    me = config.name
    names = sorted(config.participants)
    peers = {keys.peer_done(name): name for name in names if name != me}
    n_peers = len(peers)
    deaf_to, deaf_from = _test_deafness(me)
    tick_key = keys.tick
    step_us = config.step_us
    recv = clock.recv
    report = done_pub.put
    tell_peers = peer_pub.put if n_peers else None
    step_participant = participant.step
    take_outbox = context.take_outbox
    run_deferred = context.run_deferred
    stop_kind, grant_kind, report_kind = TickKind.STOP, TickKind.GRANT, TickKind.REPORT
    every = CHECKPOINT_STEPS

    expected = 0  # the next step to compute
    horizon = 0  # steps below it may start on the others' dones
    # the coordinator gets every done (until a grant) or checkpoints only (under one)
    dense = True
    before: dict[str, tuple[int, bytes]] = {}  # others' dones of step expected - 1
    current: dict[str, tuple[int, bytes]] = {}  # others' dones of step expected (early)
    own: tuple[int, bytes] = (0, b"")  # this participant's block of step expected - 1
    last_done: bytes | None = None  # of step expected - 1
    prior_done: bytes | None = None  # of step expected - 2
    silence = _Silence(config, "tick or done")
    n_seen = 0  # clock messages received
    cpu = time.thread_time_ns
    step_ns = deferred_ns = 0  # this thread's CPU in the participant's step, deferred work

    def run_step(info: StepInfo, inbox: list, on_peers: bool) -> None:
        """Compute one step, send its done; the dones and blocks move on by one step."""
        nonlocal expected, before, current, own, last_done, prior_done, step_ns, deferred_ns
        step = info.step
        t0 = cpu()
        step_participant(info, inbox)
        step_ns += cpu() - t0
        n, block, outbox = take_outbox()
        done = encode_done(step, n, block, on_peers=on_peers)
        if tell_peers is not None:
            tell_peers(done)
        if dense or tell_peers is None or step % every == 0 or step + 1 >= horizon:
            report(done)
        if outbox and mirror is not None:
            mirror.put(outbox)
        t0 = cpu()
        run_deferred()  # the participant's file output, off the critical path
        deferred_ns += cpu() - t0
        prior_done, last_done, own = last_done, done, (n, block)
        expected = step + 1
        before, current = current, {}

    while True:
        sample = recv()
        key = str(sample.key_expr)
        peer = peers.get(key)
        if peer is not None:
            n_seen += 1
            try:
                step, n, block, final, _ = decode_done(sample.payload.to_bytes())
            except SchemaError as exc:
                raise RunAborted(f"bad done from {peer!r}: {exc}") from exc
            if final or (deaf_to is not None and peer == deaf_to and step >= deaf_from):
                continue
            if step == expected - 1:
                before[peer] = (n, block)
            elif step == expected:
                current[peer] = (n, block)
            elif step > expected:
                raise RunAborted(f"done {step} of {peer!r} arrived while at step {expected}")
        elif key == tick_key:
            raw = sample.payload.to_bytes()
            if not raw:  # the poker: only check the clock
                silence.check(n_seen, expected)
                continue
            n_seen += 1
            try:
                step, t_us, kind, blocks = decode_tick(raw)
                if step == expected and kind in (TickKind.STEP, stop_kind):
                    inbox = block_messages(blocks) if blocks else []
            except SchemaError as exc:
                raise RunAborted(f"bad tick: {exc}") from exc
            if kind == grant_kind:
                horizon = max(horizon, step)
                dense = False
            elif kind == report_kind:
                dense = True
                if prior_done is not None:
                    report(prior_done)
                if last_done is not None:
                    report(as_answer(last_done))
                continue
            elif step == expected:
                dense = True
                on_peers = expected > 0 and len(before) == n_peers
                info = StepInfo(step, t_us, step_us)
                if kind == stop_kind:
                    _finish(participant, context, info, inbox, report, _cpu_report(expected, step_ns, deferred_ns))
                    return
                run_step(info, inbox, on_peers)
            elif step > expected:
                raise RunAborted(f"tick {step} arrived while expecting {expected}")
            else:
                dense = True
                if last_done is not None and step == expected - 1:
                    report(last_done)  # the coordinator missed our done: say it again
                continue
        else:
            continue  # a stranger's
        # every step the others' dones and the horizon allow, in a row
        while 0 < expected < horizon and len(before) == n_peers:
            before[me] = own
            blocks = [(name, *before[name]) for name in names if before[name][0]]
            try:
                inbox = block_messages(blocks) if blocks else []
            except SchemaError as exc:
                raise RunAborted(f"bad message block in a done: {exc}") from exc
            run_step(StepInfo(expected, expected * step_us, step_us), inbox, True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bridge.runner", description=__doc__)
    parser.add_argument("--config", help="RunnerConfig JSON file (default: standard input)")
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="join through this endpoint instead of the one in the config (another host)",
    )
    parser.add_argument("--out-dir", help="write outputs here instead of the config's out_dir")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=os.environ.get("SKYGROUND_LOG", "WARNING"),
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )
    _die_with_parent()
    # The launcher, not the terminal, decides when to stop; SIGTERM unwinds cleanly.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(EXIT_FAILED))
    text = Path(args.config).read_text() if args.config else sys.stdin.read()
    config = RunnerConfig.from_json(text)
    if args.connect:
        # keep the run's mode: peer to a remote coordinator, client behind a router
        options = replace(
            ConnectionOptions.from_json(config.connection), connect=tuple(args.connect), listen=()
        )
        config = replace(config, connection=options.to_json())
    if args.out_dir:
        Path(args.out_dir).mkdir(parents=True, exist_ok=True)
        config = replace(config, out_dir=str(Path(args.out_dir).resolve()))
    try:
        return run(config)
    except RunAborted as exc:
        print(f"skyground participant {config.name}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BadParameters as exc:
        print(f"skyground participant {config.name}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:
        traceback.print_exc()
        print(f"skyground participant {config.name}: crashed: {exc!r}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
