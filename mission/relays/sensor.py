"""Ground-sensor controller participant (Sec. 3.1.2): one process per sensor.

Each sensor s_i runs its own potential-field controller, (3.5)-(3.11) with the weights of
Algorithm 3.1, as each OctoRoACH would: it observes its own and its team-mates' poses on
``mocap/<name>`` (velocity from differentiated mocap), the relay's pose for the start rule,
and commands its rover through MAVLink (:class:`mission.kit.rover.RoverDriver`:
arm, OFFBOARD, acceleration + turn-rate setpoints). The team visits the world's targets
in order (:class:`mission.relays.potential.TargetSchedule`: every sensor's controller
switches on the same poses, no messages needed). The sensors start when the relay is at
its height (:func:`mission.kit.flight.at_height`), mission time 0.

Every ``report_every_s`` it hands its radio a ``report_bytes`` payload for the base
station (``net/tx/<sensor>``): the sensor data the network exists to carry; the monitor
counts what arrives.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from bridge.inbox import Inbox
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import tx_key
from bridge.schemas.net import Medium, PayloadTx
from mission.relays.obstacles import load_world
from mission.kit.bodies import BodyTracker
from mission.relays.potential import RegionRoam, SensorGains, TargetSchedule, sensor_command, sensor_terms
from mission.kit.flight import at_height
from mission.kit.rover import RoverDriver


@dataclass(frozen=True)
class Params:
    """Scenario parameters of one sensor's controller."""

    sensor: str = param(ref="body", doc="the rover this controller drives (its mocap/<sensor> stream)")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    team: tuple[str, ...] = param(ref="body", doc="every sensor of the team (itself may be listed)")
    relay: str = param(ref="body", doc="the aerial relay: the sensors start when it is at its height")
    relay_height_m: float = param(1.0, unit="m", gt=0, doc="the relay's flight height (start rule)")
    start_tolerance_m: float = param(0.05, unit="m", gt=0, doc="start once the relay is this close below its height")
    world: str = param("fig_3_3", doc="world of obstacles and targets (mission/relays/worlds/<name>.toml or a path)")
    beta: tuple[float, float, float] = param((0.295, 0.125, 0.105), symbol="beta_1..3 (Alg. 3.1)",
                                             doc="potential-field weights, Sec. 3.1.3")
    k0: float = param(0.75, unit="1/s", gt=0, symbol="k_0 (3.11)", doc="speed damping, Sec. 3.1.3")
    k1: float = param(0.75, unit="1/s", gt=0, symbol="k_1 (3.11)", doc="heading gain, Sec. 3.1.3")
    delta_r: float = param(1.0, unit="m", gt=0, symbol="delta_r", doc="relay coverage radius, Sec. 3.1.3")
    d_osens: float = param(0.4, unit="m", gt=0, symbol="d_osens (3.6)", doc="sensing distance to a target's centre (chosen)")
    d_ocol: float = param(0.26, unit="m", gt=0, symbol="d_ocol (3.8)",
                          doc="inter-sensor clearance distance between the footprints (chosen)")
    d_obj: float = param(0.3, unit="m", gt=0, symbol="d_obj (3.10)", doc="obstacle influence distance (chosen)")
    footprint_radius_m: float = param(0.0716, unit="m", ge=0,
                                      doc="circle around the 0.13 x 0.06 m platform; rho_o and the (3.8) gap are measured from it")
    max_accel: float = param(1.0, unit="m/s^2", gt=0, doc="|a_i| bound (the rover's GND_MAX_ACC)")
    max_turn_rate: float = param(3.0, unit="rad/s", gt=0, doc="|omega_i| bound (the rover's physics)")
    target: str | None = param(None, doc="the one target region assigned to this sensor (Sec. 3.2.4); "
                                         "none: the team visits the world's targets in order")
    start_at_s: float | None = param(None, unit="s", ge=0,
                                     doc="start at this bus time instead of when the relay is at its height")
    eta: tuple[float, float, float] | None = param(None, symbol="eta_t, eta_c, eta_rep (3.25)",
                                                   doc="fixed weights of (3.25) (Sec. 3.2.4, Table 3.1: "
                                                       "0.6, 0.4, 0.4), no cohesion term; none: Algorithm 3.1")
    roam: bool = param(True, doc="with target: keep moving inside the region once there (Sec. 3.2.5, "
                                 "mission.relays.potential.RegionRoam); false: stop at its centre")
    roam_give_up_s: float = param(4.0, unit="s", gt=0, doc="an aim point inside the region not reached "
                                                           "this long is replaced (chosen)")
    report_to: str | None = param("base", doc="radio node the sensor data goes to (none: no reports)")
    report_bytes: int = param(100, unit="B", ge=1, doc="size of one sensor report")
    report_every_s: float = param(0.1, unit="s", gt=0, doc="period of the reports")

    def __post_init__(self) -> None:
        try:
            SensorGains(self.beta, self.k0, self.k1, self.delta_r, self.d_osens, self.d_ocol, self.d_obj,
                        self.footprint_radius_m)
        except ValueError as exc:
            raise ParamError("beta" if "beta" in str(exc) else "d_ocol", str(exc)) from None
        try:
            load_world(self.world)
        except (OSError, KeyError, ValueError) as exc:
            raise ParamError("world", str(exc)) from None
        if self.target is not None and self.target not in {t.name for t in load_world(self.world).targets}:
            raise ParamError("target", f"no target {self.target!r} in world {self.world!r}")


class SensorController:
    """One ground sensor's controller on the bus (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.world = load_world(p.world)
        self.gains = SensorGains(p.beta, p.k0, p.k1, p.delta_r, p.d_osens, p.d_ocol, p.d_obj,
                                 p.footprint_radius_m, p.eta)
        self.assigned = None if p.target is None else {t.name: t for t in self.world.targets}[p.target]
        self.roam = (RegionRoam(self.assigned, p.d_osens, context.rng("roam"), p.roam_give_up_s)
                     if self.assigned is not None and p.roam else None)
        self.team = tuple(dict.fromkeys((p.sensor, *p.team)))
        self.others = tuple(n for n in self.team if n != p.sensor)
        self.bodies = BodyTracker((*self.team, p.relay), velocities=(p.sensor,))
        self.rover = RoverDriver(p.system_id, p.max_accel, p.max_turn_rate)
        self.schedule = TargetSchedule(self.world.targets, p.d_osens)
        self.tx_key = tx_key(p.sensor)
        self.publishes = (self.rover.in_key, self.tx_key)
        self.subscribes = {**self.bodies.subscribes, self.rover.out_key: None}
        self.start_us: int | None = None
        self.report_every = max(1, round(p.report_every_s * 1e6 / context.step_us))
        self.reports_sent = 0
        self.weight_switches = 0
        self._last_eta = None

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        p = self.p
        self.bodies.update(inbox)
        accel = turn = 0.0
        if self.start_us is None and (info.t_us >= round(p.start_at_s * 1e6) if p.start_at_s is not None
                                      else at_height(self.bodies.get(p.relay), p.relay_height_m,
                                                           p.start_tolerance_m)):
            self.start_us = info.t_us
        me = self.bodies.get(p.sensor)
        if self.start_us is not None and me is not None and self.bodies.ready():
            positions = [self.bodies.position(n) for n in self.team]
            if self.assigned is None:
                target = self.schedule.update(info.t_us, positions)
            elif self.roam is not None:
                target = self.roam.update(info.t_us, me.position)
            else:
                target = self.assigned
            terms = sensor_terms(me.position, [self.bodies.position(n) for n in self.others], target,
                                 self.world.obstacles, self.gains)
            if terms.eta != self._last_eta:
                self.weight_switches += self._last_eta is not None
                self._last_eta = terms.eta
            heading = me.heading
            speed = float(me.velocity[0] * math.cos(heading) + me.velocity[1] * math.sin(heading))
            accel, turn = sensor_command(terms.gradient, speed, heading, self.gains)
        frames = self.rover.step(info.t_us, inbox.payload(self.rover.out_key), accel, turn)
        if frames:
            self.context.publish(self.rover.in_key, frames)
        if p.report_to is not None and self.start_us is not None and info.step % self.report_every == 0:
            body = struct.pack("<Q", info.t_us).ljust(p.report_bytes, b"\0")
            self.context.publish(self.tx_key, PayloadTx(self.reports_sent, p.report_to, Medium.RF, body).encode())
            self.reports_sent += 1

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        start = self.start_us
        return {
            "sensor": self.p.sensor,
            "start_s": None if start is None else start / 1e6,
            "targets_switched_s": [round(t / 1e6, 3) for t in self.schedule.sensed_us] if start else [],
            "targets_switched_after_start_s": [round((t - start) / 1e6, 3) for t in self.schedule.sensed_us]
            if start else [],
            "offboard": self.rover.ready,
            "refused_commands": self.rover.refused,
            "weight_switches": self.weight_switches,
            "reports_sent": self.reports_sent,
            **({"region_reached_after_start_s": None if self.roam.reached_us is None or start is None
                else round((self.roam.reached_us - start) / 1e6, 3),
                "roam_aims_drawn": self.roam.aims_drawn} if self.roam is not None else {}),
        }


def create(context: ParticipantContext) -> SensorController:
    return SensorController(context)
