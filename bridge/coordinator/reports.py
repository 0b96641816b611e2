"""Where everyone stands under checkpoint dones, and ``REPORT`` rounds to ask them."""

from __future__ import annotations

import time
from collections.abc import Callable

from bridge.coordinator.bus import CoordinatorBus
from bridge.coordinator.result import CoordinatorError
from bridge.schemas.clock import SchemaError, decode_done, done_is_answer


class Ledger:
    """The dones seen while following checkpoints (from step ``first`` on).

    Attributes
    ----------
    latest : dict
        Name -> newest step it reported done.
    reports : dict
        Step -> name -> done, for the steps not everyone is past.
    """

    def __init__(self, expected: list[str], first: int) -> None:
        self.expected = expected
        self.latest = dict.fromkeys(expected, first - 1)
        self.reports: dict[int, dict[str, bytes]] = {}

    @property
    def progress(self) -> int:
        """The newest step every participant has done."""
        return min(self.latest.values())

    @property
    def newest(self) -> int:
        """The newest step anyone has done (a participant that stops computing step k
        holds the others after k: the step a failure is named at)."""
        return max(self.latest.values())

    def record(self, name: str, data: bytes) -> bool:
        """Keep a done; whether it answers a REPORT request."""
        try:
            done_step, _, _, final, _ = decode_done(data)
        except SchemaError as exc:
            raise CoordinatorError(f"participant {name!r} sent a bad done: {exc}", self.latest[name] + 1) from exc
        if final or done_step < self.progress:
            return False  # a stop answer cannot come here; an old repeat changes nothing
        self.reports.setdefault(done_step, {})[name] = data
        if done_step > self.latest[name]:
            self.latest[name] = done_step
        return done_is_answer(data)

    def forget_before(self, step: int) -> None:
        for old in [k for k in self.reports if k < step]:
            del self.reports[old]

    def blocks(self, step: int) -> list[tuple[str, int, bytes]]:
        """The messages of ``step`` by sender, senders sorted: what tick ``step + 1`` carries."""
        blocks = []
        for sender in self.expected:
            _, n_messages, block, _, _ = decode_done(self.reports[step][sender])
            if n_messages:
                blocks.append((sender, n_messages, block))
        return blocks

    def dones_from(self, step: int) -> dict[int, list[tuple[str, bytes]]]:
        """The dones of ``step`` and later, as :attr:`CoordinatorBus.early` keeps them."""
        return {k: list(by_name.items()) for k, by_name in self.reports.items() if k >= step}


def report_round(bus: CoordinatorBus, ledger: Ledger, wait_s: float,
                 on_wake: Callable[[], None] | None = None) -> list[str]:
    """Send a REPORT tick and gather the answers for up to ``wait_s``; the names of those
    that did not answer. ``on_wake`` runs on every poke (a health check that may raise)."""
    bus.send_report_request()
    answered: set[str] = set()
    deadline = time.monotonic() + wait_s
    bus.poker.poke_at(deadline)
    while len(answered) < len(ledger.expected):
        name, data = bus.next_done()
        if name is not None:
            if ledger.record(name, data):
                answered.add(name)
            continue
        if on_wake is not None:
            on_wake()
        if time.monotonic() >= deadline:
            break
    bus.poker.poke_at(None)
    return sorted(set(ledger.expected) - answered)
