"""Aerial relay controller participant of Sec. 3.1 (one relay): (3.12)-(3.14) through MAVLink.

Observes the relay's and every sensor's pose on ``mocap/<name>`` (velocities from
differentiated mocap) and its radio's RSS table ``net/rss/<relay>`` (logged, not used: the
controller of Sec. 3.1 works on the disc model of Definition 3.3). Takes off to its fixed
height (:class:`mission.kit.flight.OffboardFlight`), then flies
u_r = -k3 grad U_r - k4 q_r' (3.14, damping sign corrected, docs/relays.md) turned into
roll, pitch and thrust by dynamic inversion (2.50).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from mission.kit.bodies import BodyTracker, RssTracker
from mission.relays.potential import RelayGains, relay_command
from mission.kit.flight import FlightConfig, OffboardFlight
from vehicles.params import load_quadrotor_params


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the relay's controller."""

    relay: str = param(ref="body", doc="the quadrotor relay (its mocap/<relay> stream)")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    sensors: tuple[str, ...] = param(ref="body", doc="the ground sensors it keeps covered")
    height_m: float = param(1.0, unit="m", gt=0, doc="fixed flight height above the obstacles (chosen)")
    eta_r: float = param(0.425, gt=0, symbol="eta_r (3.13)", doc="Sec. 3.1.3")
    k3: float = param(0.95, gt=0, symbol="k_3 (3.14)", doc="Sec. 3.1.3")
    k4: float = param(0.85, unit="1/s", gt=0, symbol="k_4 (3.14)", doc="velocity damping, Sec. 3.1.3")
    delta_r: float = param(1.0, unit="m", gt=0, symbol="delta_r", doc="coverage radius, Sec. 3.1.3")
    takeoff_s: float = param(3.0, unit="s", gt=0, doc="minimum-jerk climb to the height")
    start_tolerance_m: float = param(0.05, unit="m", gt=0, doc="(3.14) starts once this close below the height")
    drag_compensation_n_s_per_m: float = param(
        0.0, unit="N s/m", ge=0, doc="horizontal rotor drag the inversion cancels so the relay flies (3.4); "
        "0: (2.50) as printed")
    max_total_thrust_n: float | None = param(None, unit="N", gt=0, symbol="4 f_max",
                                             doc="thrust of normalized command 1 (default: the vehicle's)")


class RelayController:
    """The single relay's controller on the bus (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.gains = RelayGains(p.eta_r, p.k3, p.k4, p.delta_r)
        thrust = p.max_total_thrust_n or load_quadrotor_params().max_total_thrust_n
        self.flight = OffboardFlight(p.system_id, FlightConfig(
            p.height_m, thrust, takeoff_s=p.takeoff_s, height_tolerance_m=p.start_tolerance_m,
            step_s=context.step_us * 1e-6, drag_n_s_per_m=p.drag_compensation_n_s_per_m))
        self.bodies = BodyTracker((p.relay, *p.sensors), velocities=(p.relay,))
        self.rss = RssTracker(p.relay)
        self.publishes = (self.flight.in_key,)
        self.subscribes = {**self.bodies.subscribes, **self.rss.subscribes, self.flight.out_key: None}
        self.min_sensor_rss = math.inf

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        p = self.p
        self.bodies.update(inbox)
        self.rss.update(inbox)
        me = self.bodies.get(p.relay)
        u = None
        if self.flight.flying and self.bodies.ready():
            u = relay_command(me.position, me.velocity, [self.bodies.position(s) for s in p.sensors], self.gains)
            self.min_sensor_rss = min(self.min_sensor_rss, *(self.rss.rss_from(s) for s in p.sensors))
        frames = self.flight.step(info.t_us, inbox.payload(self.flight.out_key), me, u)
        if frames:
            self.context.publish(self.flight.in_key, frames)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        since = self.flight.flying_since_us
        return {
            "relay": self.p.relay,
            "phase": self.flight.phase.name.lower(),
            "flying_since_s": None if since is None else since / 1e6,
            "min_sensor_rss_dbw": None if math.isinf(self.min_sensor_rss) else round(self.min_sensor_rss, 3),
            "refused_commands": self.flight.refused,
        }


def create(context: ParticipantContext) -> RelayController:
    return RelayController(context)
