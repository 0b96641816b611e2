"""The coordinator's tick loop: it owns simulated time.

It sends tick ``k`` (time ``k * step_us``) carrying every message of step ``k-1`` and
gathers every participant's done ``k`` before anything else happens (protocol in
:mod:`bridge.schemas.clock`). Under the one-hop barrier participants start steps below a
granted horizon on each other's dones, and the loop sends a tick only for step 0, at the
horizon, at the stop, and after a done that says its sender lacked another's; with two
participants or more, once a horizon is granted it follows checkpoint dones only
(:func:`bridge.coordinator.grants.follow_checkpoints`) until the horizon, a stall or a failure.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Collection
from typing import TYPE_CHECKING

import zenoh

from bridge.barrier import BarrierMode
from bridge.coordinator.bus import CoordinatorBus
from bridge.coordinator.collect import collect
from bridge.coordinator.grants import Grants, follow_checkpoints
from bridge.coordinator.joins import Joins
from bridge.coordinator.pacing import Pacer, Progress, ProgressShown
from bridge.coordinator.result import RunResult
from bridge.coordinator.watchdog import Frozen, HealthCheck, Watchdog
from bridge.schemas.clock import TickKind, encode_tick
from bridge.schemas.keys import RunKeys

if TYPE_CHECKING:  # annotations only: the launcher builds it (bridge.security.run)
    from bridge.security.declared import DoneKeys


class Coordinator:
    """Drive one run of ``expected`` participants over an open zenoh session.

    A participant that does not answer within ``timeout_s``, whose liveliness token
    disappears, or whose process the launcher sees die, ends the run with a
    :class:`CoordinatorError` naming it and the step.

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
    frozen : callable, optional
        Called with a participant's name: how its local process is stopped while alive
        (``"stopped by SIGSTOP or Ctrl-Z"``), else None; tells a participant that stopped
        answering from one that left.
    progress : callable, optional
        Called now and then with the completed step count and the wall time of the step
        loop so far (joins left out, as in the summary's ``rtf``), and once at the end.
    barrier : BarrierMode
        ``ONE_HOP``: the participants read each other's dones; grant them horizons while
        every done says it started on them. Never with ``rtf`` pacing.
    done_keys : DoneKeys, optional
        A secure run's check that the messages of every done are on keys its sender
        declared (:mod:`bridge.security.declared`); a done that fails it is refused.
    untimed : collection of str
        Participants whose done is awaited without ``timeout_s``: the Python API's on the
        multi-process bus, whose caller decides when a step ends (:mod:`skyground.api`).
        Leaving the bus still fails the run.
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
        frozen: Frozen | None = None,
        progress: Progress | None = None,
        barrier: BarrierMode = BarrierMode.TICK,
        done_keys: DoneKeys | None = None,
        untimed: Collection[str] = (),
    ) -> None:
        self.expected = sorted(expected)
        self.step_us = step_us
        self.steps = steps
        self.rtf = rtf
        self.join_timeout_s = join_timeout_s
        self.health_check = health_check or (lambda stopping: None)
        self.progress = progress or (lambda step, wall: None)
        self.result = RunResult()
        self._stop = threading.Event()
        self._bus = CoordinatorBus(session, keys, self.expected, self.result, done_keys)
        self._joins = Joins(session, keys, self.expected, self._bus.poker, done_keys)
        self._watchdog = Watchdog(self._bus, self._joins, timeout_s, self.health_check, frozen,
                                  frozenset(untimed))
        one_hop = barrier is BarrierMode.ONE_HOP and rtf == 0
        self._grants = Grants(self._bus, one_hop, steps, self._stop)
        # alone, a participant reports every done: there are no checkpoints to follow
        self._checkpoints = one_hop and len(self.expected) > 1

    def request_stop(self) -> None:
        """Finish at the next step boundary (Ctrl-C); summaries are still collected."""
        self._stop.set()

    def run(self) -> RunResult:
        """Run to the end. Raises :class:`CoordinatorError` on failure."""
        start = loop_start = time.monotonic()
        try:
            self._joins.wait(start, self.join_timeout_s, self.health_check, self._stop)
            loop_start = time.monotonic()
            self._loop(ProgressShown(self.progress, loop_start), loop_start)
        finally:
            self._bus.poker.stop()
            now = time.monotonic()
            self.result.wall_time_s = now - start
            if not self.result.loop_wall_s:
                self.result.loop_wall_s = now - loop_start
        self.progress(self.result.steps, self.result.loop_wall_s)  # the summary's rtf
        return self.result

    def _stopping(self, step: int) -> bool:
        """Whether ``step`` is the stop step: the run's last, or a user's stop once the
        horizon already granted is reached (everyone stops there)."""
        if self.steps is not None and step >= self.steps:
            return True
        return step >= self._grants.horizon and self._stop.is_set()

    def _loop(self, shown: ProgressShown, loop_start: float) -> None:
        bus, grants, result, step_us = self._bus, self._grants, self.result, self.step_us
        pacer = Pacer(self.rtf, step_us, self._stop, loop_start)
        step = 0
        blocks: list[tuple[str, int, bytes]] = []  # the messages of step - 1
        quiet_tick = encode_tick(0, 0, TickKind.STEP, [])  # tick `step` if nobody published
        while True:
            stopping = self._stopping(step)
            if stopping:
                result.loop_wall_s = time.monotonic() - loop_start
                tick = encode_tick(step, step * step_us, TickKind.STOP, blocks)
            else:
                pacer.wait(step)
                tick = encode_tick(step, step * step_us, TickKind.STEP, blocks) if blocks else quiet_tick
            if stopping or grants.tick_needed(step):
                bus.send_tick(tick)
            result.steps = step
            shown.show(step)
            # the bookkeeping happens while the participants compute, not between the
            # last done and the next tick
            quiet_tick = encode_tick(step + 1, (step + 1) * step_us, TickKind.STEP, [])
            gathered = collect(bus, self._watchdog, step, tick, stopping)
            if stopping:
                result.summaries = {name: gathered.dones[name][3] for name in self.expected}
                result.stopped_by_user = self.steps is None or step < self.steps
                return
            granted = grants.after_step(step, gathered.all_on_peers)
            blocks = gathered.blocks()
            step += 1
            if granted and self._checkpoints:
                step, blocks = follow_checkpoints(bus, self._watchdog, grants, shown, step, blocks)
                grants.streak = 0
                quiet_tick = encode_tick(step, step * step_us, TickKind.STEP, [])
