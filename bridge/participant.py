"""Participant SDK: what a vehicle, channel or mission process is written against.

A participant module declares its parameters (``Params``, a frozen dataclass of
:func:`bridge.params.param` fields) and defines ``create(context) -> Participant``. The
participant declares the keys it publishes and the key patterns it subscribes to, each
with the decoder of its schema. The SDK parses and validates the parameters before step 0
(``context.params`` is the parsed ``Params``), joins the bus, and for every tick hands
:meth:`Participant.step` an :class:`bridge.inbox.Inbox` of the previous step's messages,
decoded and routed by pattern; everything published goes to the others with the "done".
The participant never sees zenoh, never parses a key or a parameter.

Example
-------
>>> from dataclasses import dataclass
>>> from bridge.params import param
>>> @dataclass(frozen=True)
... class Params:
...     greeting: str = param("hi", doc="what to say")
>>> class Echo:
...     publishes = ("echo/{name}",)
...     subscribes = {"echo/*": bytes.decode}
...     def __init__(self, context): self.context = context
...     def step(self, info, inbox):
...         heard = inbox.values("echo/*")
...         self.context.publish(f"echo/{self.context.name}", self.context.params.greeting.encode())
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np
import zenoh

from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.inbox import Decoder, Inbox, Routed, Router, decoded_inbox, subscriptions_of
from bridge.params import params_class, parse_params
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

    ``publishes`` (keys) and ``subscribes`` (key patterns mapped to decoders, or a plain
    sequence of patterns for raw payloads) are relative to the run prefix; ``{name}`` is
    replaced by the participant's name. They are declared once, at join.

    ``finish`` and ``close`` are optional: without ``finish`` the summary is empty, without
    ``close`` there is nothing to release.
    """

    publishes: Sequence[str]
    subscribes: Sequence[str] | Mapping[str, Decoder]

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        """Compute one step from the messages of the previous one; publish through the context."""

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        """Take the messages of the last step and return this participant's summary.

        ``info.step`` is the number of steps that were run (the stop tick's step).
        """

    def close(self) -> None:
        """Release resources (files, FMU instances); called on every exit path."""


class PublishError(RuntimeError):
    """Publishing on a key the participant did not declare."""


class SummaryError(TypeError):
    """``finish`` returned something that is not a summary table."""


@dataclass
class ParticipantContext:
    """What the SDK gives a participant: identity, parameters, randomness, outputs, publishing.

    Attributes
    ----------
    name : str
        Participant name.
    params : Params dataclass
        Its parameters from the scenario, parsed into the module's ``Params``.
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
    plot_format : str
        File type of the figures it writes (``png``, ``pdf`` or ``svg``: ``--plot-format``);
        save them with :func:`bridge.figure_files.save_figure`.
    """

    name: str
    params: Any
    seed: int
    step_us: int
    out_dir: Path
    scenario: str = ""
    scenario_participants: tuple[str, ...] = ()
    plot_format: str = DEFAULT_PLOT_FORMAT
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

    def drop_step(self) -> None:
        """Forget what a step given up half-way queued: its deferred work and its messages
        (the in-process bus, when a second stop signal interrupts a step)."""
        self._deferred.clear()
        self._outbox.clear()

    def take_outbox(self) -> tuple[int, bytes, list[tuple[int, str, bytes]]]:
        """Remove and return what was published since the last call (count, block, raw)."""
        outbox = self.take_published()
        return (len(outbox), encode_messages(outbox), outbox) if outbox else (0, b"", outbox)

    def take_published(self) -> list[tuple[int, str, bytes]]:
        """Remove and return the ``(seq, key, payload)`` published since the last call,
        not encoded into a block (the in-process bus, which hands messages on as they are)."""
        if not self._outbox:
            return []
        outbox, self._outbox = self._outbox, []
        return outbox


def expand_keys(patterns: Sequence[str], name: str) -> tuple[str, ...]:
    """Replace ``{name}`` in declared key patterns and validate them."""
    out = []
    for pattern in patterns:
        key = pattern.replace("{name}", name)
        validate_relative_key(key)
        zenoh.KeyExpr(key)  # raises on a malformed expression
        out.append(key)
    return tuple(out)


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


def create_context(module: Any, name: str, raw_params: Mapping[str, Any], *, seed: int, step_us: int,
                   out_dir: Path, scenario: str = "", participants: tuple[str, ...] = (),
                   plot_format: str = DEFAULT_PLOT_FORMAT) -> ParticipantContext:
    """The context of participant ``name`` of ``module``, its parameters parsed as declared.

    Raises
    ------
    ParamError
        When ``raw_params`` does not fit the module's ``Params`` (bridge.params).
    """
    params = parse_params(params_class(module), raw_params)
    return ParticipantContext(name=name, params=params, seed=seed, step_us=step_us,
                              out_dir=Path(out_dir), scenario=scenario,
                              scenario_participants=tuple(participants), plot_format=plot_format)


class Mounted:
    """A participant as the SDK drives it: created, its keys declared, its inbox routed.

    The runner (multi-process bus) and :class:`bridge.local_bus.LocalBus` (in-process) both
    drive participants through this, so both apply the same declaration and routing rules.
    """

    def __init__(self, module: Any, context: ParticipantContext) -> None:
        self.context = context
        self.participant = module.create(context)
        self.publishes = expand_keys(self.participant.publishes, context.name)
        subscriptions = subscriptions_of(self.participant.subscribes)
        self.subscribes = expand_keys(tuple(subscriptions), context.name)
        self.router = Router(dict(zip(self.subscribes, subscriptions.values(), strict=True)))
        context.declare_publishes(self.publishes)

    @property
    def name(self) -> str:
        return self.context.name

    def step(self, info: StepInfo, messages: Sequence[Message]) -> None:
        """Route the previous step's ``messages`` and compute one step."""
        self.participant.step(info, self.router.inbox(messages))

    def step_routed(self, info: StepInfo, routed: Sequence[Routed]) -> None:
        """Compute one step on messages already routed to this participant
        (:class:`bridge.inbox.Fanout`, the in-process bus)."""
        self.participant.step(info, decoded_inbox(routed))

    def finish(self, info: StepInfo, messages: Sequence[Message]) -> dict:
        """The participant's summary (``{}`` without a ``finish``), JSON-ready."""
        return self.finish_routed(info, self.router.routed(messages))

    def finish_routed(self, info: StepInfo, routed: Sequence[Routed]) -> dict:
        """:meth:`finish` on messages already routed to this participant."""
        finish = getattr(self.participant, "finish", None)
        summary = jsonable(finish(info, decoded_inbox(routed))) if finish else None
        if summary is None:
            return {}
        if not isinstance(summary, dict):
            raise SummaryError(f"finish() returned a {type(summary).__name__}, not a dict for summary.json")
        return summary

    def close(self) -> None:
        close = getattr(self.participant, "close", None)
        if close is not None:
            close()


def in_process(module, name: str, params: Mapping[str, Any], out_dir: Path, step_us: int = 10_000,
               seed: int = 0) -> Mounted:
    """One participant of ``module`` set up as the runner sets it up, without a bus.

    For unit tests of one participant: call ``mounted.step(info, messages)``, read
    ``mounted.context.take_outbox()`` and call ``mounted.context.run_deferred()`` as the
    runner does. Several participants together: :class:`bridge.local_bus.LocalBus`.
    """
    context = create_context(module, name, params, seed=seed, step_us=step_us, out_dir=Path(out_dir))
    return Mounted(module, context)
