"""Hand-offs between the phases of a chained mission: wait for a phase event, report one's own.

A phase of a chained mission (docs/full-mission.md) starts when an earlier phase says so
on the bus: a :class:`bridge.schemas.team.PhaseEvent` on ``mission/<participant>/phase``
(:func:`bridge.schemas.team.phase_key`). :class:`StartAfter` is the scenario's (or the
role's) description of that event, :class:`HandOff` waits for it, and
:func:`publish_phase` announces this participant's own events on its phase key. A phase
without ``start_after`` starts at once.

The one hand-off rule, for every phase that waits (the role-taking wrapper's
``start_after`` and a module's own): the awaited event starts the phase; a ``failed`` of
the awaited phase before it fails the waiting phase too, for good, with the reason
"<participant> failed: <its reason>" (a failed lift: "lift failed: ..."), so a chain
whose first link failed reports every later link failed and why, instead of waiting on
the ground to the end of the run. With ``phase`` set, only that phase's events count.
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext
from bridge.schemas.clock import SchemaError
from bridge.schemas.team import PhaseEvent, phase_key


@dataclass(frozen=True)
class StartAfter:
    """The phase event a participant waits for before it starts."""

    participant: str = param(ref="participant", doc="whose phase key (mission/<participant>/phase) to watch")
    phase: str | None = param(None, doc="the event's phase (none: any phase of that participant)")
    event: str = param("done", choices=("started", "done"), doc="the event that starts this participant "
                       "(a failed of the awaited phase fails this one)")


class HandOff:
    """Waits for a :class:`StartAfter` event (or none: started from the first step); see the
    module docstring for the rule.

    Attributes
    ----------
    started_us : int or None
        Bus time of the step the event arrived in (0 without ``start_after``), µs.
    event : PhaseEvent or None
        The event that started it, or the ``failed`` that failed it.
    failure : str
        Why the awaited phase will never start this one ("" unless it failed).
    """

    def __init__(self, start_after: StartAfter | None) -> None:
        self.start_after = start_after
        self.key = None if start_after is None else phase_key(start_after.participant)
        self.subscribes = {} if self.key is None else {self.key: PhaseEvent.decode}
        self.started_us: int | None = 0 if start_after is None else None
        self.event: PhaseEvent | None = None
        self.failure = ""

    @property
    def started(self) -> bool:
        return self.started_us is not None

    @property
    def settled(self) -> bool:
        """Whether the wait is over: started, or failed for good."""
        return self.started or bool(self.failure)

    def see(self, t_us: int, event: PhaseEvent) -> None:
        """Apply the rule to one event of the awaited participant, arrived in the step of ``t_us``."""
        want = self.start_after
        if self.settled or want.phase not in (None, event.phase):
            return
        if event.event == want.event:
            self.started_us, self.event = t_us, event
        elif event.event == "failed":
            self.event = event
            self.failure = f"{want.participant} failed: {event.detail.get('reason', 'no reason given')}"

    def update(self, t_us: int, inbox: Inbox) -> bool:
        """Look at this step's phase events; True once the awaited one has arrived."""
        if not self.settled:
            for event in inbox.values(self.key):
                if not isinstance(event, SchemaError):
                    self.see(t_us, event)
        return self.started


def publish_phase(context: ParticipantContext, phase: str, event: str, t_us: int, **detail) -> PhaseEvent:
    """Publish ``PhaseEvent(phase, event, t_s, detail)`` on this participant's phase key."""
    message = PhaseEvent(phase, event, round(t_us / 1e6, 6), detail)
    context.publish(phase_key(context.name), message.encode())
    return message
