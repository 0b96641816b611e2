"""A participant that does nothing: the bus benchmark's load, and a template."""

from __future__ import annotations

from collections.abc import Sequence

from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message


class Noop:
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()

    def __init__(self, context: ParticipantContext) -> None:
        self.context = context

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        pass

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        return {}

    def close(self) -> None:
        pass


def create(context: ParticipantContext) -> Noop:
    return Noop(context)
