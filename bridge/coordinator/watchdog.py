"""Failure detection: a participant that died, left or stopped answering ends the run.

Three independent signals (docs/bus.md, "Failure detection"): the launcher's view of its
children (``health_check``), a vanished liveliness token (:attr:`Joins.left`), and no done
within ``timeout_s``. All are looked at on the poker's visits only, so no step pays for a
clock read; the poker also visits at a step's timeout deadline. A token that vanished
while the launcher sees its process stopped (``frozen``: by SIGSTOP, its zenoh session's
lease ran out) is a participant not answering, not one that left.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Container

from bridge.coordinator.bus import CoordinatorBus
from bridge.coordinator.joins import Joins
from bridge.coordinator.reports import Ledger, report_round
from bridge.coordinator.result import CoordinatorError

HealthCheck = Callable[[bool], str | None]  # (stopping) -> why a local process died, or None
Frozen = Callable[[str], str | None]  # name -> how its live local process is stopped, or None
RESEND_S = 1.0  # re-send a tick that got no answer this long (lost-on-connect safety net)
LEFT_GRACE_S = 0.3  # how long a done may trail its sender's vanished liveliness token
REPORT_WAIT_S = 0.5  # how long a failing run waits for the others' answers to name the step


class Watchdog:
    """Raises :class:`CoordinatorError` naming the participant and the step.

    ``untimed``: participants whose done may take any time (the Python API's, stepped
    when its caller says); they still fail the run when they leave or die. While one holds
    a step, the re-sent tick is the others' only clock message, so it is re-sent often
    enough for their own silence check (``timeout_s``, :class:`bridge.runner.link.Silence`):
    every ``min(RESEND_S, timeout_s / 4)``.
    """

    def __init__(self, bus: CoordinatorBus, joins: Joins, timeout_s: float, health_check: HealthCheck,
                 frozen: Frozen | None = None, untimed: Container[str] = ()) -> None:
        self.bus = bus
        self.untimed = untimed
        self.resend_s = min(RESEND_S, timeout_s / 4) if untimed else RESEND_S
        self.joins = joins
        self.expected = joins.expected
        self.timeout_s = timeout_s
        self.health_check = health_check
        self.frozen = frozen or (lambda name: None)

    def silent(self, names: list[str], step: int) -> str:
        """Why ``names`` did not finish ``step`` within the timeout, with the state of those
        whose process the launcher sees stopped."""
        states = [f"{name}'s process is {state}" for name in names if (state := self.frozen(name))]
        why = f": {'; '.join(states)}" if states else ""
        return f"participant(s) {', '.join(names)} did not finish step {step} within {self.timeout_s:g} s{why}"

    def watch_step(self, step: int, tick: bytes, stopping: bool) -> StepWatch:
        """Start watching the gathering of ``step``'s dones (at its first poke)."""
        return StepWatch(self, step, tick, stopping)

    def check_checkpoints(self, ledger: Ledger) -> None:
        """While following checkpoints: raise when a participant died or left, at the
        newest step the others finished (asked for with a REPORT round)."""
        problem = self.health_check(False)
        left = self.joins.left.intersection(self.expected)
        if not problem and not left:
            return
        report_round(self.bus, ledger, REPORT_WAIT_S)
        if not problem:
            problem = self.why_left(sorted(left)[0], False)
        at = ledger.newest
        self.bus.result.steps = at
        raise CoordinatorError(f"{problem} at step {at}", at)

    def why_left(self, name: str, stopping: bool) -> str:
        """Prefer the launcher's account (exit code, signal, frozen) of a vanished participant."""
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            problem = self.health_check(stopping)
            if problem and repr(name) in problem:
                return problem
            state = self.frozen(name)
            if state is not None:  # its process is there: its session's lease ran out
                return f"participant {name!r} is not answering (its process is {state}, its bus session timed out)"
            time.sleep(0.05)
        return f"participant {name!r} left the bus"


class StepWatch:
    """The watch over one step: its timeout and the re-send of its tick count from the
    step's first poke (at most ``POKE_S`` after the tick); ``tick`` is re-sent also when
    it never went out (under the one-hop barrier)."""

    def __init__(self, watchdog: Watchdog, step: int, tick: bytes, stopping: bool) -> None:
        self.watchdog = watchdog
        self.step = step
        self.tick = tick
        self.stopping = stopping
        self.started = self.last_sent = time.monotonic()
        self.left_since: float | None = None
        watchdog.bus.poker.poke_at(self.started + watchdog.timeout_s)

    def check(self, finished: Container[str]) -> None:
        """On a poke, ``finished`` holding those whose done is in."""
        dog, step = self.watchdog, self.step
        now = time.monotonic()
        problem = dog.health_check(self.stopping)
        if problem:
            raise CoordinatorError(f"{problem} at step {step}", step)
        left = [name for name in dog.expected if name in dog.joins.left and name not in finished]
        if left:
            # A participant that answered the stop tick exits at once; behind a router its
            # token's removal can overtake its last done. Give the done LEFT_GRACE_S to
            # arrive before calling the participant gone.
            if self.left_since is None:
                self.left_since = now
            elif now - self.left_since >= LEFT_GRACE_S:
                raise CoordinatorError(f"{dog.why_left(left[0], self.stopping)} at step {step}", step)
        if now - self.started >= dog.timeout_s:
            waiting = [name for name in dog.expected if name not in finished]
            if any(name not in dog.untimed for name in waiting):
                raise CoordinatorError(dog.silent(waiting, step), step)
        if now - self.last_sent > dog.resend_s:
            dog.bus.send_tick(self.tick)
            self.last_sent = now
