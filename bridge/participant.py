"""Participant SDK: what a vehicle, channel or mission process is written against.

A participant module defines ``create(context) -> Participant``. The SDK joins the bus,
then for every tick delivers the messages of the previous step that match the
participant's subscriptions, calls :meth:`Participant.step`, and hands everything it
published to the coordinator with its "done". The participant never sees zenoh.

Example
-------
>>> class Echo:
...     publishes = ("echo/{name}",)
...     subscribes = ("echo/*",)
...     def __init__(self, context): self.context = context
...     def step(self, info, inbox):
...         self.context.publish(f"echo/{self.context.name}", b"hi")
...     def finish(self, info, inbox): return {"seen": 0}
...     def close(self): pass
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np
import zenoh

from bridge.schemas.clock import Message, encode_messages
from bridge.schemas.keys import validate_relative_key

log = logging.getLogger(__name__)


def participant_seed(seed: int, name: str) -> np.random.SeedSequence:
    """The seed sequence of participant ``name`` in a run seeded with ``seed``.

    Derived from the scenario seed and a hash of the name only, so it does not depend on
    start order, host or process id.
    """
    digest = hashlib.sha256(name.encode()).digest()
    return np.random.SeedSequence(entropy=seed, spawn_key=(int.from_bytes(digest[:8], "little"),))


class StepInfo(NamedTuple):
    """Where the run is.

    Attributes
    ----------
    step : int
        Step being computed, from 0.
    t_us : int
        Simulated time at the start of the step, microseconds.
    dt_us : int
        Bus step, microseconds; the step covers ``[t_us, t_us + dt_us)``.
    """

    step: int
    t_us: int
    dt_us: int

    @property
    def t_s(self) -> float:
        return self.t_us * 1e-6

    @property
    def dt_s(self) -> float:
        return self.dt_us * 1e-6


class Participant(Protocol):
    """The role every lockstep participant plays.

    ``publishes`` and ``subscribes`` are key expressions relative to the run prefix;
    ``{name}`` is replaced by the participant's name. They are declared once, at join.
    """

    publishes: Sequence[str]
    subscribes: Sequence[str]

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        """Compute one step from the messages of the previous one; publish through the context."""

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        """Take the messages of the last step and return this participant's summary.

        ``info.step`` is the number of steps that were run (the stop tick's step).
        """

    def close(self) -> None:
        """Release resources (files, FMU instances); called on every exit path."""


class PublishError(RuntimeError):
    """Publishing on a key the participant did not declare."""


@dataclass
class ParticipantContext:
    """What the SDK gives a participant: identity, parameters, randomness, outputs, publishing.

    Attributes
    ----------
    name : str
        Participant name.
    params : dict
        Its parameters from the scenario.
    seed : int
        Scenario seed.
    step_us : int
        Bus step, microseconds.
    out_dir : Path
        Run output folder; write files named after ``name``.
    scenario : str
        Scenario name.
    scenario_participants : tuple of str
        Names of every participant of the run (e.g. to know the other radios).
    """

    name: str
    params: dict
    seed: int
    step_us: int
    out_dir: Path
    scenario: str = ""
    scenario_participants: tuple[str, ...] = ()
    _publishes: tuple[zenoh.KeyExpr, ...] = ()
    _outbox: list[tuple[int, str, bytes]] = field(default_factory=list)
    _seq: int = 0
    _allowed: dict[str, bool] = field(default_factory=dict)
    _deferred: list[Callable[[], object]] = field(default_factory=list)

    def rng(self, stream: str = "") -> np.random.Generator:
        """A generator seeded from the scenario seed, this participant's name and ``stream``."""
        return np.random.default_rng(participant_seed(self.seed, f"{self.name}/{stream}"))

    def declare_publishes(self, keys: Sequence[str]) -> None:
        """Set the keys this participant may publish on (expanded patterns, at join)."""
        self._publishes = tuple(zenoh.KeyExpr(k) for k in keys)
        self._allowed.clear()

    def publish(self, key: str, payload: bytes) -> None:
        """Publish ``payload`` on ``key`` (relative); subscribers get it at the next step."""
        allowed = self._allowed.get(key)
        if allowed is None:
            validate_relative_key(key)
            expr = zenoh.KeyExpr(key)
            allowed = any(decl.includes(expr) for decl in self._publishes)
            self._allowed[key] = allowed
        if not allowed:
            raise PublishError(f"participant {self.name!r} did not declare publishing on {key!r}")
        self._outbox.append((self._seq, key, bytes(payload)))
        self._seq += 1

    def defer(self, work: Callable[[], object]) -> None:
        """Run ``work`` after this step's done is on the bus, before the next step.

        For what no other participant waits for (CSV rows, logs, tlogs): the runner does
        it while the coordinator gathers the other dones, so it leaves the lockstep
        critical path. Deferred work runs in order, once; an exception in it fails the
        participant like one in ``step``.
        """
        self._deferred.append(work)

    def run_deferred(self) -> None:
        """Run and forget the work given to :meth:`defer` (the runner calls this)."""
        work = self._deferred
        while work:  # work deferred by deferred work runs too
            batch = work[:]
            work.clear()
            for item in batch:
                item()

    def take_outbox(self) -> tuple[int, bytes, list[tuple[int, str, bytes]]]:
        """Remove and return what was published since the last call (count, block, raw)."""
        if not self._outbox:
            return 0, b"", []
        outbox, self._outbox = self._outbox, []
        return len(outbox), encode_messages(outbox), outbox


def expand_keys(patterns: Sequence[str], name: str) -> tuple[str, ...]:
    """Replace ``{name}`` in declared key patterns and validate them."""
    out = []
    for pattern in patterns:
        key = pattern.replace("{name}", name)
        validate_relative_key(key)
        zenoh.KeyExpr(key)  # raises on a malformed expression
        out.append(key)
    return tuple(out)


class InboxFilter:
    """Selects the messages matching a participant's subscriptions (cached per key)."""

    def __init__(self, subscribes: Sequence[str]) -> None:
        self._exprs = tuple(zenoh.KeyExpr(s) for s in subscribes)
        self._cache: dict[str, bool] = {}

    def matches(self, key: str) -> bool:
        hit = self._cache.get(key)
        if hit is None:
            expr = zenoh.KeyExpr(key)
            hit = any(sub.intersects(expr) for sub in self._exprs)
            self._cache[key] = hit
        return hit

    def select(self, messages: Sequence[Message]) -> list[Message]:
        return [m for m in messages if self.matches(m.key)]


def jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays inside a summary to plain JSON types."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def in_process(
    module, name: str, params: dict, out_dir: Path, step_us: int = 10_000, seed: int = 0
) -> tuple[ParticipantContext, Participant]:
    """A participant of ``module`` and its context, set up as the runner does, without a bus.

    For tests and in-process benchmark baselines: call ``participant.step`` directly, read
    ``context.take_outbox()`` and call ``context.run_deferred()`` as the runner does.
    """
    context = ParticipantContext(name=name, params=params, seed=seed, step_us=step_us,
                                 out_dir=Path(out_dir))
    participant = module.create(context)
    context.declare_publishes(expand_keys(participant.publishes, name))
    return context, participant

