"""A participant of your own, beside its scenario: watch a body's altitude.

It reads ``state/<body>`` every step, keeps the highest altitude and when it was reached,
publishes ``mission/<name>/alarm`` once, the first time the body climbs above
``alarm_m``, and reports all three in ``summary.json`` (``participants.<name>``).
``my.toml`` beside it names it ``module = "alt_alarm"``; ``skyground run my.toml`` finds
it there from any working directory (docs/sdk.md, "Where a module is found").
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import state
from bridge.schemas.state import BodyState


@dataclass(frozen=True)
class Params:
    """What the scenario may set (``[participants.params]``)."""

    body: str = param("quad1", ref="body", doc="the body whose altitude is watched")
    alarm_m: float = param(1.0, unit="m", gt=0, doc="altitude (ENU z) above which the alarm goes off once")


class AltitudeAlarm:
    """Highest altitude of one body, and an alarm above a threshold."""

    publishes = ("mission/{name}/alarm",)

    def __init__(self, context: ParticipantContext) -> None:
        self.context, self.p = context, context.params
        self.key = state(self.p.body)
        self.subscribes = {self.key: BodyState.decode}
        self.alarm_key = f"mission/{context.name}/alarm"
        self.max_altitude_m = None
        self.t_max_us = self.t_alarm_us = None

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        latest = inbox.latest(self.key)
        if latest is None:
            return
        altitude_m = float(latest.position[2])
        if self.max_altitude_m is None or altitude_m > self.max_altitude_m:
            self.max_altitude_m, self.t_max_us = altitude_m, latest.t_us
        if self.t_alarm_us is None and altitude_m > self.p.alarm_m:
            self.t_alarm_us = latest.t_us
            self.context.publish(self.alarm_key, f"{altitude_m:.3f}".encode())

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        """The summary entry: sim times in s, None where nothing was seen."""
        return {
            "max_altitude_m": self.max_altitude_m,
            "t_max_s": None if self.t_max_us is None else self.t_max_us / 1e6,
            "t_alarm_s": None if self.t_alarm_us is None else self.t_alarm_us / 1e6,
        }


def create(context: ParticipantContext) -> AltitudeAlarm:
    return AltitudeAlarm(context)
