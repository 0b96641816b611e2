"""Drives a ground rover as the tracking mission's receiver: constant speed, turn-rate profile.

The real-robot variant of the point-mass receiver (4.12): ``vehicles.rover_participant``
(the unicycle (3.3), OctoRoACH limits) commanded over MAVLink by
:class:`mission.kit.rover.RoverDriver` (arm, OFFBOARD, then forward
acceleration and turn rate every step). The forward acceleration holds the speed,
a = k_v (v - speed) from the rover's own speed (its ``state/<rover>``, as its wheel
odometry would give it); the turn rate is the same profile as the point-mass receiver's
(:class:`vehicles.point_mass_receiver.TurnProfile`), from the first OFFBOARD step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyState
from mission.kit.rover import RoverDriver
from vehicles.point_mass_receiver import TurnProfile
from vehicles.point_mass_receiver_participant import TurnTable


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the rover's driver (module docstring)."""

    rover: str = param(ref="body", doc="the rover carrying the optical receiver")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    speed_m_s: float = param(0.5, unit="m/s", gt=0, symbol="v (4.12)",
                             doc="speed to hold (OctoRoACH top speed 0.5 m/s)")
    speed_gain: float = param(4.0, unit="1/s", gt=0, doc="speed hold gain k_v")
    turn: TurnTable = param(default_factory=TurnTable, doc="turn-rate profile")


class ReceiverDriver:
    """The driver on the bus (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.driver = RoverDriver(p.system_id)
        self.profile = TurnProfile(p.turn.amplitude_rad_s, p.turn.period_s, p.turn.phase_rad)
        self.key = state_key(p.rover)
        self.publishes = (self.driver.in_key,)
        self.subscribes = {self.driver.out_key: None, self.key: BodyState.decode}
        self.state: BodyState | None = None
        self.start_us: int | None = None
        self.speeds: list[float] = []

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self.state = inbox.latest(self.key, self.state)
        speed = 0.0 if self.state is None else float(np.hypot(*self.state.velocity[:2]))
        accel, turn = 0.0, 0.0
        if self.driver.ready:
            if self.start_us is None:
                self.start_us = info.t_us
            accel = self.p.speed_gain * (self.p.speed_m_s - speed)
            turn = self.profile.omega((info.t_us - self.start_us) * 1e-6)
            self.speeds.append(speed)
        frames = self.driver.step(info.t_us, inbox.payload(self.driver.out_key), accel, turn)
        if frames:
            self.context.publish(self.driver.in_key, frames)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        s = np.asarray(self.speeds, float)
        return {
            "rover": self.p.rover,
            "offboard_since_s": None if self.start_us is None else self.start_us / 1e6,
            "speed_m_s": None if s.size == 0 else {"mean": round(float(s.mean()), 4),
                                                   "max": round(float(s.max()), 4)},
            "refused_commands": self.driver.refused,
        }


def create(context: ParticipantContext) -> ReceiverDriver:
    return ReceiverDriver(context)
