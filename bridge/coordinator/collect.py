"""Gathering the dones of one step."""

from __future__ import annotations

from typing import NamedTuple

from bridge.coordinator.bus import CoordinatorBus
from bridge.coordinator.result import CoordinatorError
from bridge.coordinator.watchdog import StepWatch, Watchdog
from bridge.schemas.clock import DONE_ON_PEERS, SchemaError, decode_done, encode_done


class StepDones(NamedTuple):
    """Every done of one step.

    Attributes
    ----------
    dones : dict
        Name -> ``(n_messages, block, final, summary)``.
    senders : list of str
        Those that published something, unsorted.
    all_on_peers : bool
        Whether every done said its sender held every other done of the step before.
    """

    dones: dict[str, tuple[int, bytes, bool, dict]]
    senders: list[str]
    all_on_peers: bool

    def blocks(self) -> list[tuple[str, int, bytes]]:
        """The step's messages as the next tick carries them: by sender name, each in
        publication order."""
        return [(name, *self.dones[name][:2]) for name in sorted(self.senders)]


_QUIET = (0, b"", False, {})  # the entry of a done without messages


def collect(bus: CoordinatorBus, watchdog: Watchdog, step: int, tick: bytes, stopping: bool) -> StepDones:
    """Wait for every done of ``step`` (``tick`` is what the watchdog re-sends).

    A done without messages is recognised by its bytes, without decoding. Dones of later
    steps (the one-hop barrier lets participants run ahead) are kept for their call in
    ``bus.early``; late repeats of earlier steps are dropped.
    """
    expected = watchdog.expected
    dones: dict[str, tuple] = {}
    senders: list[str] = []
    all_on_peers = True
    quiet = encode_done(step, 0, b"")
    quiet_on_peers = encode_done(step, 0, b"", on_peers=True)
    early = bus.early.pop(step, [])
    early.reverse()  # popped from the end, in arrival order
    watch: StepWatch | None = None
    while len(dones) < len(expected):
        if early:
            name, data = early.pop()
        else:
            name, data = bus.next_done()
            if name is None:  # the poker
                if watch is None:
                    watch = watchdog.watch_step(step, tick, stopping)
                watch.check(dones)
                continue
        if data == quiet and not stopping:  # the tick path's common case first
            if name not in dones:
                dones[name] = _QUIET
                all_on_peers = False
            continue
        if data == quiet_on_peers and not stopping:
            dones.setdefault(name, _QUIET)
            continue
        try:
            done_step, n_messages, block, final, summary = decode_done(data)
        except SchemaError as exc:
            raise CoordinatorError(f"participant {name!r} sent a bad done: {exc}", step) from exc
        if n_messages and bus.done_keys is not None:
            why = bus.done_keys.undeclared(name, n_messages, block)
            if why is not None:
                bus.refuse(name, done_step, why)
                continue
        if done_step > step and not final:
            bus.early.setdefault(done_step, []).append((name, data))
            continue
        if done_step != step or final != stopping or name in dones:
            continue  # a late repeat of an earlier step, or a repeated done
        dones[name] = (n_messages, block, final, summary)
        if not data[1] & DONE_ON_PEERS:
            all_on_peers = False
        if n_messages:
            senders.append(name)
    return StepDones(dones, senders, all_on_peers)
