"""A participant that does nothing: the bus benchmark's load, and a template.

It declares no parameters (an empty table only), publishes and subscribes to nothing, and
relies on the SDK's defaults for ``finish`` (empty summary) and ``close``.
"""

from __future__ import annotations

from bridge.inbox import Inbox
from bridge.participant import ParticipantContext, StepInfo


class Noop:
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()

    def __init__(self, context: ParticipantContext) -> None:
        self.context = context

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        pass


def create(context: ParticipantContext) -> Noop:
    return Noop(context)
