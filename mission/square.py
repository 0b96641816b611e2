"""Fly a square: take off to ``height_m``, visit the corners of a ``side_m`` square, land."""

from dataclasses import dataclass

import numpy as np

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from mission.kit.bodies import BodyTracker
from mission.kit.flight import FlightConfig, OffboardFlight
from mission.kit.holds import position_hold
from mission.kit.minimum_jerk import minimum_jerk

CORNERS = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)])


@dataclass(frozen=True)
class Params:
    """What the scenario may set (``[participants.params]``)."""

    body: str = param("quad1", ref="body", doc="the quadrotor (its mocap/<body> stream)")
    system_id: int = param(1, ref="system_id", doc="its MAVLink system id")
    height_m: float = param(1.5, unit="m", gt=0, le=50, doc="flight height")
    side_m: float = param(2.0, unit="m", gt=0, le=50, doc="side of the square, first leg east")
    leg_s: float = param(4.0, unit="s", ge=1, le=600, doc="minimum-jerk time from one corner to the next")


class Square:
    """Take off, fly the square's four legs from the pad, land (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        self.p = p = context.params
        config = FlightConfig.of_quadrotor(p.height_m, context.step_us * 1e-6)
        self.flight = OffboardFlight(p.system_id, config, context=context)
        self.bodies = BodyTracker((p.body,))
        self.publishes = self.flight.publishes
        self.subscribes = {**self.bodies.subscribes, **self.flight.subscribes}

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self.bodies.update(inbox)
        view, accel = self.bodies.get(self.p.body), None
        if self.flight.flying:   # since the first pose at the height: the square's time
            t = (info.t_us - self.flight.flying_since_us) * 1e-6
            leg = int(t // self.p.leg_s)
            if leg < 4:   # reference: a minimum-jerk move per leg, tracked by a PD on the error
                a, b = (self.flight.pad[:2] + self.p.side_m * CORNERS[k] for k in (leg, leg + 1))
                r, dr, ddr = minimum_jerk(a, b, self.p.leg_s, t - leg * self.p.leg_s)
                accel = ddr + position_hold(r, view.position[:2], view.velocity[:2] - dr, 4.0, 4.0)
            else:
                self.flight.land()
        self.flight.pump(info.t_us, inbox, view, accel)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        return {"landed": self.flight.landed, "refused_commands": self.flight.refused}


create = Square  # the SDK calls create(context)
