"""The coordinator's end of the clock: ticks out, dones in, counted."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import zenoh

from bridge.coordinator.result import RunResult
from bridge.poker import Poker
from bridge.schemas.clock import encode_grant, encode_report_request
from bridge.schemas.keys import RunKeys

if TYPE_CHECKING:  # annotations only: the launcher builds it (bridge.security.run)
    from bridge.security.declared import DoneKeys

log = logging.getLogger(__name__)


class CoordinatorBus:
    """Tick publisher and done FIFO of one run.

    Dones are read from zenoh's FIFO in the coordinator's thread (no Python relay per
    message, 20-40 % faster than callback + queue); :attr:`poker` wakes it every
    ``POKE_S`` (:mod:`bridge.poker`) so that health checks and timeouts still run.
    Everything sent and received is counted in :attr:`result`.

    Attributes
    ----------
    early : dict
        Dones of steps after the one being gathered, step -> [(name, done)] in arrival
        order: under the one-hop barrier participants may run ahead up to the horizon.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys, expected: list[str], result: RunResult,
                 done_keys: DoneKeys | None = None) -> None:
        self.result = result
        self.done_keys = done_keys
        self.early: dict[int, list[tuple[str, bytes]]] = {}
        self._tick_pub = session.declare_publisher(
            keys.tick, congestion_control=zenoh.CongestionControl.BLOCK, express=True
        )
        self._dones = session.declare_subscriber(keys.done.any)
        self._names = {keys.done(name): name for name in expected}
        self._wake_key = keys.done_wake
        self.poker = Poker(session, keys.done_wake, "coordinator-watchdog")

    def send_tick(self, tick: bytes) -> None:
        self._tick_pub.put(tick)
        self.result.ticks_sent += 1

    def send_grant(self, horizon: int) -> None:
        self._tick_pub.put(encode_grant(horizon))
        self.result.grants_sent += 1

    def send_report_request(self) -> None:
        self._tick_pub.put(encode_report_request())
        self.result.report_requests += 1

    def refuse(self, name: str, step: int, why: str) -> None:
        """Count a done whose messages ``name`` may not send; one line for the first."""
        refused = self.result.refused
        if name not in refused:
            log.warning("refused a done of step %d claiming to be from participant %r: it carries %s, "
                        "a key %r did not declare", step, name, why, name)
        refused[name] = refused.get(name, 0) + 1

    def next_done(self) -> tuple[str | None, bytes]:
        """Block for the next done: ``(sender, done)``, or ``(None, b"")`` for a poke.
        Samples of strangers on the done keys are skipped."""
        while True:
            sample = self._dones.recv()
            key = str(sample.key_expr)
            name = self._names.get(key)
            if name is not None:
                self.result.dones_received += 1
                return name, sample.payload.to_bytes()
            if key == self._wake_key:
                return None, b""
