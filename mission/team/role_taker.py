"""A phase's participant that takes its role from the planner at run time.

``mission.team.role_taker`` wraps a participant module (``module``) whose parameters
(``params``) are written for a role, not for a vehicle: every vehicle, system id or role
parameter in them is a template (:mod:`mission.team.templates`: ``"{role}"``,
``"{role.system_id}"``, ``"{role.params.drop_xy}"``, ``"{kind:relay}"``). The wrapper

* waits for the planner's :class:`bridge.schemas.team.RoleAssignment` (``mission/coalition/roles``)
  and, with ``start_after``, for a :class:`bridge.schemas.team.PhaseEvent` of another phase
  (``start_after = { participant = "lift", event = "done" }``), by the one hand-off rule of
  every waiting phase (:mod:`mission.kit.handoff`: a ``failed`` of the awaited phase fails
  this one, "lift failed: <its reason>");
* then fills the templates from the assignment and mounts the wrapped participant, which
  from then on is stepped as if it were mounted directly (its own keys and decoders); a
  wrapped module that does not publish its own phase events gets a ``started`` from the
  wrapper on ``mission/<name>/phase``;
* at a new revision that moves its role to another vehicle (a re-plan after a loss), it
  finishes the running participant (its summary is kept under ``handed_over``; it sends
  nothing more, so the vehicle it flew is left to that vehicle's own failsafe) and mounts
  a new one on the new holder, writing its files into ``<run>/<name>-revision-<r>/``;
  a revision that keeps its vehicle keeps the running participant (restarting it would fly
  its takeoff again), even where a teammate changed;
* at a revision with ``feasible = false``, or without its role, or when the phase it waits
  for fails, it finishes the running participant and publishes ``failed`` with the reason;
* once the wrapped module has published its own ``done``, the phase is over: later
  revisions neither move nor stop it (the module may still be landing its vehicle), as the
  planner keeps a member whose phase is done.

The system id or thrust a template asks for is the vehicle's, from the run's scenario
(:mod:`mission.team.fleet`). Like :mod:`mission.coalition.staffed`, the wrapper cannot
know its participant's keys before the roles arrive, so it subscribes to every key and
routes the messages through the participant's own subscriptions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bridge.inbox import Router, subscriptions_of
from bridge.modules import wrapped_module
from bridge.params import ParamError, nearest, param, params_class, parse_params
from bridge.participant import ParticipantContext, StepInfo, expand_keys, jsonable
from bridge.schemas.clock import Message
from bridge.schemas.team import ROLES_KEY, PhaseEvent, RoleAssignment, phase_key
from mission.kit.handoff import HandOff, StartAfter
from mission.team.fleet import FACTS, run_vehicle_facts
from mission.team.templates import Filler, TemplateError, templates_in


@dataclass(frozen=True)
class Params:
    """What the scenario sets (see the module docstring)."""

    module: str = param(doc="the participant module run in the role, e.g. mission.relays.learning_relay")
    role: str = param(doc="the role taken, by name: lifter, relay-1 .. relay-K, mule, sensor")
    params: dict = param(default_factory=dict, doc="its parameters, with templates for vehicles and role "
                         "parameters (docs/full-mission.md, Templates)")
    start_after: StartAfter | None = param(None, doc="wait for this phase event before mounting (none: at once)")
    phase: str = param("", doc="the phase its events name (empty: the role's kind)")

    def __post_init__(self) -> None:
        fields = {f.name for f in dataclasses.fields(params_class(wrapped_module(self.module)))}
        for key in self.params:
            if key not in fields:
                raise ParamError(f"params.{key}", f"{self.module} has no parameter {key!r}{nearest(key, fields)}")
        try:
            templates_in(self.params)
        except TemplateError as exc:
            raise ParamError("params", str(exc)) from None


@dataclass
class Holding:
    """The running participant: on which vehicle, since which revision and time."""

    vehicle: str
    revision: int
    t_s: float


class PhaseWatch:
    """The context the wrapped module gets: the wrapper's own, with the module's own phase
    events (on the wrapper's phase key) passed to ``seen`` as it publishes them."""

    def __init__(self, context: ParticipantContext, key: str, seen: Callable[[PhaseEvent], None]) -> None:
        self._context, self._key, self._seen = context, key, seen

    def publish(self, key: str, payload: bytes) -> None:
        self._context.publish(key, payload)
        if key == self._key:
            self._seen(PhaseEvent.decode(payload))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._context, name)


class RoleTaker:
    """The wrapper participant (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        self.context, self.p = context, context.params
        self.subscribes = {"**": None}  # the wrapped participant's keys are known once it is mounted
        self.publishes = ("**",)  # narrowed to its keys and the phase key at the mount
        self.module = wrapped_module(self.p.module)
        self.out_dir = Path(context.out_dir)
        self.phase_key = phase_key(context.name)
        self.handoff = HandOff(self.p.start_after)
        self.needs_facts = any(e.path[:1] and e.path[0] in FACTS for e in templates_in(self.p.params))
        self.assignment: RoleAssignment | None = None
        self.kind = ""  # the phase: the role's kind, once known
        self.inner: Any = None
        self.router: Router | None = None
        self.holding: Holding | None = None
        self.handed_over: list[dict] = []
        self.stopped = ""  # why it stopped for good (the phase it waits for failed)
        self.done_s: float | None = None  # when the wrapped module reported its phase done
        self.reason = ""  # why nothing runs now
        self.decisions: list[dict] = []

    # -- what arrives -------------------------------------------------------------------
    def _read(self, info: StepInfo, inbox) -> RoleAssignment | None:
        """The newest roles revision of this step; the awaited phase's events go to the hand-off."""
        newest = None
        for item in inbox:
            if item.key == ROLES_KEY:
                assignment = RoleAssignment.decode(item.payload)
                latest = newest or self.assignment
                if latest is None or assignment.revision > latest.revision:
                    newest = assignment
            elif item.key == self.handoff.key:
                self.handoff.see(info.t_us, PhaseEvent.decode(item.payload))
        return newest

    def _wait(self, was_settled: bool, info: StepInfo, inbox) -> None:
        """Note the hand-off's outcome in the step it settled (mission.kit.handoff's rule)."""
        if was_settled or not self.handoff.settled:
            return
        start = self.p.start_after
        if self.handoff.started:
            self._note(info, "start", f"{start.participant} {start.event}")
        else:
            self.stopped = self.handoff.failure
            self._stop(info, inbox, self.stopped)

    # -- decisions ----------------------------------------------------------------------
    def _note(self, info: StepInfo, what: str, why: str) -> None:
        self.decisions.append({"t_s": round(info.t_s, 6), "decision": what, "reason": why})

    def _decide(self, info: StepInfo, inbox) -> None:
        a = self.assignment
        if a is None or self.stopped:
            return
        if self.done_s is not None:  # its job is over: a later revision neither moves nor stops it
            self._note(info, "keep", f"revision {a.revision}: the phase is done since {self.done_s:g} s")
            return
        role = next((r for r in a.roles if r.name == self.p.role), None)
        if not a.feasible or role is None:
            why = (f"revision {a.revision}: no coalition can do the task: {a.reason}" if not a.feasible
                   else f"revision {a.revision} has no role {self.p.role!r}")
            if self.inner is not None or self.reason != why:
                self._stop(info, inbox, why)
            return
        self.kind = self.p.phase or role.kind
        if not self.handoff.started:
            self.reason = f"waiting for {self.p.start_after.participant} {self.p.start_after.event}"
            return
        if self.holding is not None and self.holding.vehicle == role.vehicle:
            return
        if self.inner is not None:
            self._end(info, inbox, f"{self.p.role} handed to {role.vehicle}: {a.reason}")
        self._mount(info, a, role.vehicle)

    def _stop(self, info: StepInfo, inbox, why: str) -> None:
        if self.inner is not None:
            self._end(info, inbox, why)
        self.reason = why
        self._note(info, "stop", why)
        self.context.publish(self.phase_key, PhaseEvent(self.kind or "unassigned", "failed", info.t_s,
                                                        {"role": self.p.role, "reason": why}).encode())

    def _end(self, info: StepInfo, inbox, why: str) -> None:
        finish = getattr(self.inner, "finish", None)
        summary = finish(info, self._inbox(inbox)) if finish else None
        self._close_inner()
        self.handed_over.append({"vehicle": self.holding.vehicle, "revision": self.holding.revision,
                                 "from_s": self.holding.t_s, "to_s": round(info.t_s, 6), "why": why,
                                 "summary": jsonable(summary or {})})
        self.inner, self.router, self.holding = None, None, None

    def _mount(self, info: StepInfo, a: RoleAssignment, vehicle: str) -> None:
        context, module = self.context, self.module
        facts = run_vehicle_facts(self.out_dir) if self.needs_facts else {}
        try:
            filled = Filler(a, self.p.role, facts).fill(self.p.params)
            context.params = parse_params(params_class(module), filled)
        except (TemplateError, ParamError) as exc:
            raise ParamError("params", f"{exc} (filled from roles revision {a.revision})") from None
        if self.handed_over:  # a later holder: its files beside the first holder's, not over them
            context.out_dir = self.out_dir / f"{context.name}-revision-{a.revision}"
            context.out_dir.mkdir(parents=True, exist_ok=True)
        self.inner = module.create(PhaseWatch(context, self.phase_key, self._seen))
        subscriptions = subscriptions_of(self.inner.subscribes)
        patterns = expand_keys(tuple(subscriptions), context.name)
        self.router = Router(dict(zip(patterns, subscriptions.values(), strict=True)))
        own = expand_keys(self.inner.publishes, context.name)
        context.declare_publishes((*own, self.phase_key))
        self.holding = Holding(vehicle, a.revision, round(info.t_s, 6))
        self.reason = ""
        self._note(info, "mount", f"{self.p.role} on {vehicle} (revision {a.revision})")
        if self.phase_key not in own:
            self.context.publish(self.phase_key, PhaseEvent(self.kind, "started", info.t_s, {
                "role": self.p.role, "vehicle": vehicle, "revision": a.revision}).encode())

    def _seen(self, event: PhaseEvent) -> None:
        if event.event == "done" and self.done_s is None:
            self.done_s = round(event.t_s, 6)

    # -- the SDK's calls ----------------------------------------------------------------
    def _inbox(self, inbox):
        return self.router.inbox([Message(m.sender, m.seq, m.key, m.payload) for m in inbox])

    def step(self, info: StepInfo, inbox) -> None:
        was_settled = self.handoff.settled
        newest = self._read(info, inbox)
        self._wait(was_settled, info, inbox)
        if newest is not None:
            self.assignment = newest
            self._note(info, "roles", f"revision {newest.revision}: {newest.reason}")
        if newest is not None or (self.inner is None and self.handoff.started):
            self._decide(info, inbox)
        if self.inner is not None:
            self.inner.step(info, self._inbox(inbox))

    def _state(self) -> str:
        if self.done_s is not None:
            return "done"
        if self.inner is not None:
            return "running"
        if self.assignment is None:
            return "waiting for roles"
        return self.reason or "waiting"

    def finish(self, info: StepInfo, inbox) -> dict:
        summary: dict = {}
        if self.inner is not None:
            finish = getattr(self.inner, "finish", None)
            summary = (finish(info, self._inbox(inbox)) if finish else None) or {}
        taking = {"role": self.p.role, "phase": self.kind, "state": self._state(),
                  "vehicle": None if self.holding is None else self.holding.vehicle,
                  "revision": None if self.holding is None else self.holding.revision,
                  "handed_over": self.handed_over, "decisions": self.decisions}
        return {**summary, "role_taking": taking}

    def _close_inner(self) -> None:
        close = getattr(self.inner, "close", None)
        if close is not None:
            close()

    def close(self) -> None:
        self._close_inner()


def create(context: ParticipantContext) -> RoleTaker:
    return RoleTaker(context)
