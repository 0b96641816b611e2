"""Run a mission participant only with the vehicles the coalition planner chose.

``mission.coalition.staffed`` wraps any participant module (``module``, its ``params``)
and mounts it when the coalition message (``mission/coalition``) arrives:

* if every vehicle of ``needs`` was chosen, the wrapped participant is built with its
  parameters *staffed*: every top-level list of names loses the candidates that were
  left out, and so does every top-level table keyed by names (``team``, ``springs``,
  ``sensors``, ``nodes``, ``vicinity``, ...); from then on it is stepped as if it were
  mounted directly (its own subscriptions, decoders and publishing keys);
* if one of them was left out, nothing is built: the participant idles to the end, so
  nobody arms or commands its vehicles, which stay disarmed on the ground.

This way the mission modules (``mission/relays/*``) run unchanged: the planner's choice
reaches them as their parameters, and a participant does not need to know coalitions
exist. The cost: until the message arrives (step 1, one bus step after the planner's
t = 0) the wrapper cannot know its participant's keys, so it subscribes to every key and
routes the messages itself through the participant's own subscriptions once it is built;
its publishing keys are narrowed to the participant's own at that moment. Scalar names
(``relay = "relays-0"``) are not rewritten: a scenario points them at vehicles the task
cannot do without (``needs``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from bridge.inbox import Router, subscriptions_of
from bridge.modules import wrapped_module
from bridge.params import ParamError, param, params_class, parse_params
from bridge.participant import ParticipantContext, StepInfo, expand_keys
from bridge.schemas.clock import Message
from bridge.schemas.coalition import COALITION_KEY, CoalitionAssignment
from mission.coalition.membership import CoalitionGate, Membership


@dataclass(frozen=True)
class Params:
    """What the scenario sets (see the module docstring)."""

    module: str = param(doc="the participant module to run when staffed, e.g. mission.relays.sensor")
    params: dict = param(default_factory=dict, doc="its parameters, written for the whole fleet")
    needs: tuple[str, ...] = param((), ref="body", doc="vehicles that must all be chosen for it to run "
                                   "(none: it runs once any coalition is decided)")
    # the wrapped module's parsed parameters, so the scenario loader checks them and their references
    inner: Any = dataclasses.field(init=False, default=None)

    def __post_init__(self) -> None:
        module = wrapped_module(self.module)
        try:
            inner = parse_params(params_class(module), self.params, path="params")
        except ParamError as exc:
            raise ParamError(exc.path, f"{exc.reason} (in the parameters of {self.module})") from None
        object.__setattr__(self, "inner", inner)

    def provides(self, name: str) -> dict[str, set]:
        hook = getattr(self.inner, "provides", None)
        return hook(name) if callable(hook) else {}


def staff(raw: dict, left_out: frozenset[str]) -> dict:
    """``raw`` without the left-out names in its top-level lists and tables."""
    out = {}
    for key, value in raw.items():
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
            value = [v for v in value if v not in left_out]
        elif isinstance(value, dict):
            value = {k: v for k, v in value.items() if k not in left_out}
        out[key] = value
    return out


class Staffed:
    """The wrapper participant (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        self.context, self.p = context, context.params
        self.subscribes = {"**": None}  # the wrapped participant's keys are known once it is built
        self.publishes = ("**",)  # the wrapper publishes nothing itself; narrowed when the participant is built
        self.module = wrapped_module(self.p.module)
        self.gate = CoalitionGate(self.p.needs)
        self.inner = None
        self.router: Router | None = None

    def _decide(self, inbox) -> None:
        for item in inbox:
            if item.key == COALITION_KEY:
                self.gate.decide(CoalitionAssignment.decode(item.payload))
                return

    def _mount(self) -> None:
        module, context = self.module, self.context
        context.params = parse_params(params_class(module), staff(self.p.params, self.gate.left_out()))
        self.inner = module.create(context)
        subscriptions = subscriptions_of(self.inner.subscribes)
        patterns = expand_keys(tuple(subscriptions), context.name)
        self.router = Router(dict(zip(patterns, subscriptions.values(), strict=True)))
        context.declare_publishes(expand_keys(self.inner.publishes, context.name))

    def _inbox(self, inbox):
        return self.router.inbox([Message(m.sender, m.seq, m.key, m.payload) for m in inbox])

    def step(self, info: StepInfo, inbox) -> None:
        if self.inner is None:
            if self.gate.state is Membership.UNDECIDED:
                self._decide(inbox)
                if self.gate.state is Membership.IN:
                    self._mount()
            if self.inner is None:
                return
        self.inner.step(info, self._inbox(inbox))

    def finish(self, info: StepInfo, inbox) -> dict:
        membership = {"coalition_membership": self.gate.state.value}
        if self.inner is None:
            return membership
        finish = getattr(self.inner, "finish", None)
        summary = finish(info, self._inbox(inbox)) if finish else None
        return {**(summary or {}), **membership}

    def close(self) -> None:
        close = getattr(self.inner, "close", None)
        if close is not None:
            close()


def create(context: ParticipantContext) -> Staffed:
    return Staffed(context)
