"""The lockstep coordinator: join barrier, ticks, dones, pacing, failure detection.

See :mod:`bridge.schemas.clock` for the protocol. The coordinator owns simulated time: it
sends tick ``k`` (time ``k * step_us``) carrying every message of step ``k-1``, and waits
for every participant's done ``k`` before anything else happens. A participant that does
not answer within ``timeout_s``, whose liveliness token disappears, or whose process the
launcher sees die, ends the run with a :class:`CoordinatorError` naming it and the step.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import zenoh

from bridge.connection import direct

from bridge.schemas.clock import (
    DONE_ON_PEERS,
    JoinReply,
    JoinRequest,
    SchemaError,
    TickKind,
    decode_done,
    done_is_answer,
    encode_done,
    encode_grant,
    encode_report_request,
    encode_tick,
)
from bridge.schemas.keys import RunKeys

log = logging.getLogger(__name__)

POLL_S = 0.2  # how often a waiting coordinator looks at the processes' health
RESEND_S = 1.0  # re-send a tick that got no answer this long (lost-on-connect safety net)
LEFT_GRACE_S = 0.3  # how long a done may trail its sender's vanished liveliness token
# One-hop barrier (docs/bus.md): a grant lets participants run this many steps ahead of
# the last step the coordinator has seen complete, and is renewed when half is used.
FANOUT_WINDOW = 32
# Steps in a row in which every done must say "on peers" before the coordinator grants.
FANOUT_PROBATION = 3
# Under a horizon (and with two participants or more) the coordinator sees checkpoint
# dones only (CHECKPOINT_STEPS apart). When none advances for this long it asks everyone
# for their last dones (a REPORT tick) and goes back to ticks where they stand.
CHECKPOINT_STALL_S = 0.5
# How long a failing run waits for the others' answers to name the step that failed.
REPORT_WAIT_S = 0.5


class CoordinatorError(RuntimeError):
    """The run cannot go on. ``step`` is the step that could not complete."""

    def __init__(self, message: str, step: int) -> None:
        super().__init__(message)
        self.step = step


@dataclass
class RunResult:
    """What a finished (or failed) run did."""

    steps: int = 0
    summaries: dict[str, dict] = field(default_factory=dict)
    wall_time_s: float = 0.0
    loop_wall_s: float = 0.0
    stopped_by_user: bool = False
    ticks_sent: int = 0  # step and stop ticks (fewer than steps under the one-hop barrier)
    grants_sent: int = 0
    report_requests: int = 0  # REPORT ticks (checkpoints stalled, or a failure to name)
    dones_received: int = 0  # fewer than steps x participants when following checkpoints


HealthCheck = Callable[[bool], str | None]
Progress = Callable[[int, float], None]


class Coordinator:
    """Drive one run of ``expected`` participants over an open zenoh session.

    Parameters
    ----------
    session : zenoh.Session
        Open session; the coordinator declares its entities on construction, so that it
        is ready before any participant starts.
    keys : RunKeys
        Keys of this run.
    expected : list of str
        Names of the participants that must join.
    step_us : int
        Bus step, microseconds.
    steps : int or None
        Steps to run; None runs until :meth:`request_stop`.
    rtf : float
        Real-time factor to pace at; 0 runs as fast as possible.
    timeout_s, join_timeout_s : float
        Silence after which a participant is declared failed; time allowed for joining.
    health_check : callable, optional
        Called while waiting with ``stopping``; returns an error message when a local
        process died (the launcher's view of its children).
    progress : callable, optional
        Called now and then with the completed step count and the wall time.
    fanout : bool
        The participants read each other's dones (the one-hop barrier, docs/bus.md): grant
        them horizons while every done says it started on them. Never with ``rtf`` pacing.
    """

    def __init__(
        self,
        session: zenoh.Session,
        keys: RunKeys,
        expected: list[str],
        step_us: int,
        steps: int | None,
        rtf: float = 0.0,
        timeout_s: float = 10.0,
        join_timeout_s: float = 30.0,
        health_check: HealthCheck | None = None,
        progress: Progress | None = None,
        fanout: bool = False,
    ) -> None:
        self.keys = keys
        self.expected = sorted(expected)
        self.step_us = step_us
        self.steps = steps
        self.rtf = rtf
        self.timeout_s = timeout_s
        self.join_timeout_s = join_timeout_s
        self.health_check = health_check or (lambda stopping: None)
        self.progress = progress or (lambda step, wall: None)
        self.fanout = fanout and rtf == 0
        self.result = RunResult()
        # dones of later steps, by step: under the one-hop barrier participants may run up
        # to the granted horizon ahead of the step this coordinator is gathering
        self._early: dict[int, list[tuple[str, bytes]]] = {}
        self._left: set[str] = set()
        self._started = time.monotonic()
        self._joined: dict[str, JoinRequest] = {}
        self._join_lock = threading.Lock()
        self._all_joined = threading.Event()
        self._stop = threading.Event()
        self._tick_pub = session.declare_publisher(
            keys.tick, congestion_control=zenoh.CongestionControl.BLOCK, express=True
        )
        # Dones are read from zenoh's FIFO in this thread (no Python relay per message,
        # measured 20-40 % faster than callback + queue); a watchdog pokes the FIFO with a
        # session-local sample every POLL_S so that health checks and timeouts still run.
        self._done_sub = session.declare_subscriber(keys.done_any)
        self._names_by_key = {keys.done(name): name for name in self.expected}
        self._wake_key = keys.done_wake
        self._session = session
        self._closed = threading.Event()
        # When the waiting step times out (set at its first poke): the watchdog pokes then
        # too, so a timeout fires on time rather than up to POLL_S after it.
        self._poke_at: float | None = None
        self._watchdog = threading.Thread(target=self._poke_loop, name="coordinator-watchdog", daemon=True)
        self._watchdog.start()
        self._alive_sub = session.liveliness().declare_subscriber(keys.alive_any, direct(self._on_alive))
        self._join_queryable = session.declare_queryable(keys.join, direct(self._on_join))

    # -- callbacks (zenoh threads) ---------------------------------------------------
    def _poke(self) -> None:
        self._session.put(self.keys.done_wake, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL)

    def _poke_loop(self) -> None:
        """Poke every POLL_S, and once more at a step's timeout deadline when one is set."""
        while True:
            due = self._poke_at
            wait_s = POLL_S if due is None else min(POLL_S, max(0.0, due - time.monotonic()))
            if self._closed.wait(wait_s):
                return
            if due is not None and self._poke_at == due and time.monotonic() >= due:
                self._poke_at = None  # the deadline poke is this one
            try:
                self._poke()
            except zenoh.ZError:  # session closing
                return

    def _on_alive(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            self._left.add(str(sample.key_expr).rsplit("/", 1)[-1])
            self._poke()

    def _on_join(self, query: zenoh.Query) -> None:
        try:
            request = JoinRequest.decode(query.payload.to_bytes() if query.payload else b"")
        except SchemaError as exc:
            query.reply(self.keys.join, JoinReply(False, str(exc)).encode())
            return
        with self._join_lock:
            known = self._joined.get(request.name)
            if request.name not in self.expected:
                reply = JoinReply(False, f"{request.name!r} is not a participant of this run")
            elif known is not None and (known.pid, known.host) != (request.pid, request.host):
                reply = JoinReply(False, f"{request.name!r} has already joined from another process")
            else:
                self._joined[request.name] = request
                reply = JoinReply(True)
                if len(self._joined) == len(self.expected):
                    self._all_joined.set()
        query.reply(self.keys.join, reply.encode())

    # -- control ------------------------------------------------------------------------
    def request_stop(self) -> None:
        """Finish at the next step boundary (Ctrl-C); summaries are still collected."""
        self._stop.set()

    def run(self) -> RunResult:
        """Run to the end. Raises :class:`CoordinatorError` on failure."""
        start = loop_start = self._started = time.monotonic()
        try:
            self._wait_for_joins(start)
            loop_start = time.monotonic()
            self._loop(start, loop_start)
        finally:
            self._closed.set()
            now = time.monotonic()
            self.result.wall_time_s = now - start
            if not self.result.loop_wall_s:
                self.result.loop_wall_s = now - loop_start
        self.progress(self.result.steps, self.result.wall_time_s)
        return self.result

    def _loop(self, start: float, loop_start: float) -> None:
        # Once per step, and on two shared cores every bytecode here costs throughput
        # (perf: ~2.5x the interpreter CPU per step of the raw loop's tick side): bind what
        # the loop uses, and do the bookkeeping while the participants compute, not
        # between the last done and the next tick.
        #
        # Under the one-hop barrier the participants start step k+1 on each other's dones
        # while k+1 is below the granted horizon; this loop gathers every done (timeouts,
        # health, the stop tick's messages) but sends a tick only for step 0,
        # at the horizon, at the stop, and whenever a done says its sender lacked another's.
        # With two participants or more, once a horizon is granted it follows checkpoint
        # dones only (_follow_checkpoints) until the horizon, a stall or a failure.
        blocks: list[tuple[str, int, bytes]] = []
        step = 0
        granted = 0  # the horizon: participants may compute steps below it without a tick
        streak = 0  # steps in a row whose every done said "on peers"
        half_window = FANOUT_WINDOW // 2
        last_progress = 0.0
        last_step = self.steps
        stop_requested = self._stop.is_set
        put = self._tick_pub.put
        collect = self._collect
        step_us = self.step_us
        result = self.result
        fanout = self.fanout
        checkpoints = fanout and len(self.expected) > 1  # alone, a participant reports every done
        step_kind, stop_kind = TickKind.STEP, TickKind.STOP
        quiet_tick = encode_tick(0, 0, step_kind, [])  # tick `step` if nobody published
        while True:
            # a user's stop waits for the horizon already granted: everyone stops there
            stopping = (last_step is not None and step >= last_step) or (
                step >= granted and stop_requested()
            )
            if self.rtf > 0 and not stopping:
                delay = loop_start + step * step_us * 1e-6 / self.rtf - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
            if stopping:
                result.loop_wall_s = time.monotonic() - loop_start
            if blocks or stopping:
                tick = encode_tick(step, step * step_us, stop_kind if stopping else step_kind, blocks)
            else:
                tick = quiet_tick
            send = stopping or step >= granted or streak < FANOUT_PROBATION
            if send:
                put(tick)
                result.ticks_sent += 1
            result.steps = step
            now = time.monotonic()
            if now - last_progress > 0.1:
                self.progress(step, now - start)
                last_progress = now
            quiet_tick = encode_tick(step + 1, (step + 1) * step_us, step_kind, [])
            dones, senders, on_peers = collect(step, tick, stopping)
            if stopping:
                result.summaries = {name: dones[name][3] for name in self.expected}
                result.stopped_by_user = last_step is None or step < last_step
                return
            granted_now = False
            if fanout:
                streak = streak + 1 if on_peers else 0
                if streak >= FANOUT_PROBATION and granted - step <= half_window:
                    horizon = self._renew_grant(step, granted, last_step)
                    granted_now, granted = horizon > granted, horizon
            # sorted by sender name, each in publication order
            blocks = [(name, dones[name][0], dones[name][1]) for name in sorted(senders)] if senders else []
            step += 1
            if granted_now and checkpoints:
                step, blocks, granted = self._follow_checkpoints(step, blocks, granted, last_step)
                streak = 0
                quiet_tick = encode_tick(step, step * step_us, step_kind, [])

    def _follow_checkpoints(self, step: int, blocks: list, granted: int, last_step: int | None,
                            ) -> tuple[int, list, int]:
        """Follow a granted run from ``step`` (the first step not ticked; ``blocks`` are its
        messages) on the checkpoint dones, renewing the grant; return the step to tick
        next, its messages and the horizon.

        Participants send the coordinator every CHECKPOINT_STEPS-th done and the one
        before the horizon (bridge.schemas.clock). The step after the newest done all of
        them have sent is the run's progress. It returns when everyone has done the step
        before the horizon, or, after CHECKPOINT_STALL_S without progress, with the step
        where they stand after a REPORT round. It raises when a participant dies or does
        not answer the round within ``timeout_s``, naming the step the others finished.
        """
        names = self._names_by_key
        wake = self._wake_key
        recv = self._done_sub.recv
        latest = dict.fromkeys(self.expected, step - 1)  # newest done seen from each
        reports: dict[int, dict[str, bytes]] = {}  # step -> name -> done, from progress on
        progress = step - 1  # every participant has done this step
        stall_s = min(CHECKPOINT_STALL_S, self.timeout_s / 2)
        since = last_shown = time.monotonic()
        while progress < granted - 1:
            sample = recv()
            key = str(sample.key_expr)
            name = names.get(key)
            if name is None:
                if key != wake:
                    continue
                now = time.monotonic()
                self._check_health_in_checkpoints(latest, reports)
                if now - since < stall_s:
                    continue
                silent = self._report_round(latest, reports, self.timeout_s, fail_fast=True)
                if silent:
                    at = max(latest.values())
                    self.result.steps = at
                    raise CoordinatorError(
                        f"participant(s) {', '.join(silent)} did not finish step {at} within "
                        f"{self.timeout_s:g} s", at)
                progress = min(latest.values())
                break
            self._record(name, sample.payload.to_bytes(), latest, reports)
            now_progress = min(latest.values())
            if now_progress <= progress:
                continue
            progress = now_progress
            for old in [k for k in reports if k < progress]:
                del reports[old]
            since = now = time.monotonic()
            self.result.steps = progress + 1
            if now - last_shown > 0.1:
                self.progress(progress + 1, now - self._started)
                last_shown = now
            if granted - progress <= FANOUT_WINDOW // 2:
                granted = self._renew_grant(progress, granted, last_step)
        resume = progress + 1
        if resume > step:
            done_before = reports[progress]
            blocks = []
            for sender in self.expected:
                _, n_messages, block, _, _ = decode_done(done_before[sender])
                if n_messages:
                    blocks.append((sender, n_messages, block))
        self._early = {k: list(by_name.items()) for k, by_name in reports.items() if k >= resume}
        self.result.steps = resume
        return resume, blocks, granted

    def _renew_grant(self, done_step: int, granted: int, last_step: int | None) -> int:
        """Grant FANOUT_WINDOW steps past ``done_step`` (which everyone has done), never past
        the run's last step nor after a user's stop; the horizon now in force."""
        if self._stop.is_set():
            return granted
        horizon = done_step + 1 + FANOUT_WINDOW
        if last_step is not None:
            horizon = min(horizon, last_step)
        if horizon <= max(granted, done_step + 1):
            return granted
        self._tick_pub.put(encode_grant(horizon))
        self.result.grants_sent += 1
        return horizon

    def _record(self, name: str, data: bytes, latest: dict[str, int], reports: dict) -> bool:
        """Keep a done seen while following checkpoints; whether it answers a REPORT."""
        self.result.dones_received += 1
        try:
            done_step, _, _, final, _ = decode_done(data)
        except SchemaError as exc:
            raise CoordinatorError(f"participant {name!r} sent a bad done: {exc}", latest[name] + 1) from exc
        if final or done_step < min(latest.values()):
            return False  # a stop answer cannot come here; an old repeat changes nothing
        reports.setdefault(done_step, {})[name] = data
        if done_step > latest[name]:
            latest[name] = done_step
        return done_is_answer(data)

    def _report_round(self, latest: dict[str, int], reports: dict, wait_s: float,
                      fail_fast: bool) -> list[str]:
        """Send a REPORT tick and gather the answers for up to ``wait_s``; the names of
        those that did not answer. With ``fail_fast`` a dead participant ends it at once."""
        self._tick_pub.put(encode_report_request())
        self.result.report_requests += 1
        names = self._names_by_key
        wake = self._wake_key
        recv = self._done_sub.recv
        answered: set[str] = set()
        deadline = time.monotonic() + wait_s
        self._poke_at = deadline
        while len(answered) < len(self.expected):
            sample = recv()
            key = str(sample.key_expr)
            name = names.get(key)
            if name is not None:
                if self._record(name, sample.payload.to_bytes(), latest, reports):
                    answered.add(name)
                continue
            if key != wake:
                continue
            if fail_fast:
                self._check_health_in_checkpoints(latest, reports)
            if time.monotonic() >= deadline:
                break
        self._poke_at = None
        return sorted(set(self.expected) - answered)

    def _check_health_in_checkpoints(self, latest: dict[str, int], reports: dict) -> None:
        """Raise when a participant died or left; the step named is the newest the others
        finished (a participant that stops computing step k holds the others after k)."""
        problem = self.health_check(False)
        left = self._left.intersection(self.expected)
        if not problem and not left:
            return
        self._report_round(latest, reports, REPORT_WAIT_S, fail_fast=False)
        if not problem:
            problem = self._why_left(sorted(left)[0], False)
        at = max(latest.values())
        self.result.steps = at
        raise CoordinatorError(f"{problem} at step {at}", at)

    def _wait_for_joins(self, start: float) -> None:
        while not self._all_joined.wait(POLL_S):
            problem = self.health_check(False)
            if problem:
                raise CoordinatorError(f"{problem} before the run started", 0)
            if self._stop.is_set():
                raise CoordinatorError("stopped before every participant joined", 0)
            if time.monotonic() - start > self.join_timeout_s:
                with self._join_lock:
                    missing = [n for n in self.expected if n not in self._joined]
                raise CoordinatorError(
                    f"participant(s) {', '.join(missing)} did not join within "
                    f"{self.join_timeout_s:g} s",
                    0,
                )

    def _why_left(self, name: str, stopping: bool) -> str:
        """Prefer the launcher's account (exit code, signal) of a vanished participant."""
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            problem = self.health_check(stopping)
            if problem and repr(name) in problem:
                return problem
            time.sleep(0.05)
        return f"participant {name!r} left the bus"

    def _collect(self, step: int, tick: bytes, stopping: bool) -> tuple[dict[str, tuple], list[str], bool]:
        """Wait for every done of ``step``.

        Returns name -> (n_messages, block, final, summary), the names of those that
        published something (unsorted), and whether every done said "on peers". A done
        without messages is recognised by its bytes, without decoding. Dones of later
        steps (the one-hop barrier lets participants run ahead) are kept for their call.
        The clock is read only when the watchdog pokes: the timeout and the re-send of
        ``tick`` (also one never sent, under the one-hop barrier) count from the step's
        first poke (at most POLL_S after the tick), and the watchdog pokes again at the
        timeout's deadline.
        """
        pending = len(self.expected)
        dones: dict[str, tuple] = {}
        senders: list[str] = []
        all_on_peers = True
        quiet = encode_done(step, 0, b"")
        quiet_on_peers = encode_done(step, 0, b"", on_peers=True)
        quiet_entry = (0, b"", False, {})
        names = self._names_by_key
        wake = self._wake_key
        recv = self._done_sub.recv
        result = self.result
        early = self._early.pop(step, [])
        early.reverse()  # popped from the end, in arrival order
        started = last_sent = left_since = None
        while pending:
            if early:
                name, data = early.pop()
            else:
                sample = recv()
                key = str(sample.key_expr)
                name = names.get(key)
                if name is None:
                    if key != wake:
                        continue  # a stranger's
                    now = time.monotonic()
                    if started is None:
                        started = last_sent = now
                        self._poke_at = started + self.timeout_s
                    problem = self.health_check(stopping)
                    if problem:
                        raise CoordinatorError(f"{problem} at step {step}", step)
                    left = self._left.difference(dones).intersection(self.expected)
                    if left:
                        # A participant that answered the stop tick exits at once; behind a
                        # router its token's removal can overtake its last done. Give the
                        # done LEFT_GRACE_S to arrive before calling the participant gone.
                        if left_since is None:
                            left_since = now
                        elif now - left_since >= LEFT_GRACE_S:
                            gone = sorted(left)[0]
                            raise CoordinatorError(f"{self._why_left(gone, stopping)} at step {step}", step)
                    if now - started >= self.timeout_s:
                        waiting = sorted(set(self.expected).difference(dones))
                        raise CoordinatorError(
                            f"participant(s) {', '.join(waiting)} did not finish step "
                            f"{step} within {self.timeout_s:g} s",
                            step,
                        )
                    if now - last_sent > RESEND_S:
                        self._tick_pub.put(tick)
                        self.result.ticks_sent += 1
                        last_sent = now
                    continue
                data = sample.payload.to_bytes()
                result.dones_received += 1
            if data == quiet and not stopping:  # the tick path's common case first
                if name not in dones:
                    dones[name] = quiet_entry
                    pending -= 1
                    all_on_peers = False
                continue
            if data == quiet_on_peers and not stopping:
                if name not in dones:
                    dones[name] = quiet_entry
                    pending -= 1
                continue
            try:
                done_step, n_messages, block, final, summary = decode_done(data)
            except SchemaError as exc:
                raise CoordinatorError(f"participant {name!r} sent a bad done: {exc}", step) from exc
            if done_step > step and not final:
                self._early.setdefault(done_step, []).append((name, data))
                continue
            if done_step != step or final != stopping or name in dones:
                continue  # a late repeat of an earlier step, or a repeated done
            dones[name] = (n_messages, block, final, summary)
            if not data[1] & DONE_ON_PEERS:
                all_on_peers = False
            if n_messages:
                senders.append(name)
            pending -= 1
        return dones, senders, all_on_peers
