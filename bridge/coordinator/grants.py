"""Horizons of the one-hop barrier: when the coordinator lets participants run ahead, and
how it follows them meanwhile.

Each done says whether its sender held every other done of the step before
(``DONE_ON_PEERS``). After :data:`GRANT_PROBATION` such steps in a row the coordinator
grants :data:`GRANT_WINDOW` steps past the newest step everyone has done, renewed when half
is used; below the horizon it sends no tick. Never past the run's last step, never after a
user's stop (everyone stops at the horizon already granted).

With two participants or more, under a grant they send the coordinator only every
``CHECKPOINT_STEPS``-th done and the one before the horizon (:mod:`bridge.schemas.clock`);
:func:`follow_checkpoints` takes the step after the newest done all of them have sent as
the run's progress and renews the grant from it. When none advances for
:data:`CHECKPOINT_STALL_S` a ``REPORT`` round asks everyone where they stand, and the
coordinator goes back to ticks from there.
"""

from __future__ import annotations

import threading
import time

from bridge.coordinator.bus import CoordinatorBus
from bridge.coordinator.pacing import ProgressShown
from bridge.coordinator.reports import Ledger, report_round
from bridge.coordinator.result import CoordinatorError
from bridge.coordinator.watchdog import Watchdog

GRANT_WINDOW = 32
GRANT_PROBATION = 3
# at most half of bus.timeout_s: a participant slower than the stall is asked, not failed
CHECKPOINT_STALL_S = 0.5


class Grants:
    """The horizon in force and the streak of steps that earn the next one.

    Parameters
    ----------
    enabled : bool
        The run uses the one-hop barrier; otherwise nothing is ever granted.
    last_step : int or None
        The run's last step; None for a run until stopped.
    """

    def __init__(self, bus: CoordinatorBus, enabled: bool, last_step: int | None, stop: threading.Event) -> None:
        self.bus = bus
        self.enabled = enabled
        self.last_step = last_step
        self.stop = stop
        self.horizon = 0  # participants may compute the steps below it without a tick
        self.streak = 0  # steps in a row whose every done said "on peers"

    def tick_needed(self, step: int) -> bool:
        """Whether step ``step`` goes out as a tick (not granted, or on probation)."""
        return step >= self.horizon or self.streak < GRANT_PROBATION

    def after_step(self, step: int, all_on_peers: bool) -> bool:
        """Every done of ``step`` is in; whether a new horizon was granted."""
        if not self.enabled:
            return False
        self.streak = self.streak + 1 if all_on_peers else 0
        if self.streak >= GRANT_PROBATION and self.horizon - step <= GRANT_WINDOW // 2:
            return self.renew(step)
        return False

    def renew(self, done_step: int) -> bool:
        """Grant :data:`GRANT_WINDOW` steps past ``done_step`` (which everyone has done)
        unless that is no further than the horizon in force; whether it did."""
        if self.stop.is_set():
            return False
        horizon = done_step + 1 + GRANT_WINDOW
        if self.last_step is not None:
            horizon = min(horizon, self.last_step)
        if horizon <= max(self.horizon, done_step + 1):
            return False
        self.bus.send_grant(horizon)
        self.horizon = horizon
        return True


def follow_checkpoints(bus: CoordinatorBus, watchdog: Watchdog, grants: Grants, shown: ProgressShown,
                       step: int, blocks: list) -> tuple[int, list]:
    """Follow a granted run from ``step`` (the first step not ticked; ``blocks`` are its
    messages); return the step to tick next and its messages.

    Returns when everyone has done the step before the horizon, or, after a stall, with
    the step where they stand after a REPORT round. Raises when a participant dies or does
    not answer the round within ``timeout_s``, naming the step the others finished.
    """
    ledger = Ledger(watchdog.expected, step)
    timeout_s = watchdog.timeout_s
    stall_s = min(CHECKPOINT_STALL_S, timeout_s / 2)
    progress = step - 1  # every participant has done this step
    since = time.monotonic()
    while progress < grants.horizon - 1:
        name, data = bus.next_done()
        if name is None:  # the poker
            watchdog.check_checkpoints(ledger)
            if time.monotonic() - since < stall_s:
                continue
            silent = report_round(bus, ledger, timeout_s, on_wake=lambda: watchdog.check_checkpoints(ledger))
            if silent:
                at = ledger.newest
                bus.result.steps = at
                raise CoordinatorError(watchdog.silent(silent, at), at)
            progress = ledger.progress
            break
        ledger.record(name, data)
        if ledger.progress <= progress:
            continue
        progress = ledger.progress
        ledger.forget_before(progress)
        since = time.monotonic()
        bus.result.steps = progress + 1
        shown.show(progress + 1)
        if grants.horizon - progress <= GRANT_WINDOW // 2:
            grants.renew(progress)
    resume = progress + 1
    if resume > step:
        blocks = ledger.blocks(progress)
    bus.early = ledger.dones_from(resume)
    bus.result.steps = resume
    return resume, blocks
