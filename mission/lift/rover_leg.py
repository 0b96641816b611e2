"""A short drive of a rover the lift mission placed: proof that it is free again.

Waits for the lift mission's PhaseEvent ``done`` on ``mission/<after>/phase`` (the
hand-off travels on the bus), then drives the rover through the kit's
:class:`mission.kit.rover.RoverDriver` (arm, OFFBOARD, acceleration and turn-rate
setpoints of (3.3)): ``accel_m_s2`` for ``accel_s``, coasting ``cruise_s``, braking
``accel_s``, so an unhindered rover covers accel_m_s2 accel_s (accel_s + cruise_s) metres
along the heading it kept while carried. Arming is retried as the driver's client retries
a refusal; a rover still carried keeps refusing (vehicles.rover_carried).

Summary: ``started_s`` (the ``done`` seen), ``start_m`` and ``final_m`` (the rover's
``state``), ``driven_m`` (their horizontal distance), ``refused_commands``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import phase_key, state as state_key
from bridge.schemas.state import BodyState
from bridge.schemas.team import PhaseEvent
from mission.kit.rover import RoverDriver


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the rover leg."""

    rover: str = param(ref="body", doc="the placed rover")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    after: str = param("lift", ref="participant", doc="the lift mission whose 'done' starts the leg")
    accel_m_s2: float = param(0.3, unit="m/s^2", gt=0, le=1.0, symbol="a (3.3)", doc="forward acceleration")
    accel_s: float = param(1.0, unit="s", gt=0, doc="accelerating (and braking) time")
    cruise_s: float = param(1.0, unit="s", ge=0, doc="coasting time between")


class RoverLeg:
    """The rover leg on the bus (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context, self.p = context, p
        self.driver = RoverDriver(p.system_id)
        self._state_key, self._phase_key = state_key(p.rover), phase_key(p.after)
        self.publishes = (self.driver.in_key,)
        self.subscribes = {self.driver.out_key: None, self._state_key: BodyState.decode,
                           self._phase_key: PhaseEvent.decode}
        self.state: BodyState | None = None
        self.started_us: int | None = None
        self.start_m: np.ndarray | None = None
        self.drive_us: int | None = None    # OFFBOARD accepted: the leg's clock starts

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self.state = inbox.latest(self._state_key, self.state)
        if self.started_us is None:
            for event in inbox.values(self._phase_key):
                if event.phase == "lift" and event.event == "done":
                    self.started_us = info.t_us
            if self.started_us is None:
                return
        frames = inbox.payload(self.driver.out_key)
        accel = 0.0
        if self.drive_us is not None:
            accel = self._profile((info.t_us - self.drive_us) * 1e-6)
        out = self.driver.step(info.t_us, frames, accel, 0.0)
        if self.driver.ready and self.drive_us is None:
            self.drive_us = info.t_us
            self.start_m = None if self.state is None else np.asarray(self.state.position, dtype=float)
        if out:
            self.context.publish(self.driver.in_key, out)

    def _profile(self, t: float) -> float:
        """Forward acceleration at ``t`` s into the leg: up, coast, brake, stop."""
        p = self.p
        if t < p.accel_s:
            return p.accel_m_s2
        if t < p.accel_s + p.cruise_s:
            return 0.0
        return -p.accel_m_s2 if t < 2 * p.accel_s + p.cruise_s else 0.0

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        final = None if self.state is None else np.asarray(self.state.position, dtype=float)
        driven = None
        if final is not None and self.start_m is not None:
            driven = round(float(np.linalg.norm(final[:2] - self.start_m[:2])), 6)

        def xyz(v):
            return None if v is None else [round(float(x), 6) for x in v]

        return {"started_s": None if self.started_us is None else self.started_us / 1e6,
                "start_m": xyz(self.start_m), "final_m": xyz(final), "driven_m": driven,
                "refused_commands": self.driver.refused}


def create(context: ParticipantContext) -> RoverLeg:
    return RoverLeg(context)
