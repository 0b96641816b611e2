"""Ground rover participant: unicycle (3.3) behind a PX4-SITL-like MAVLink endpoint.

Takes SET_POSITION_TARGET_LOCAL_NED acceleration + yaw-rate setpoints in offboard
(docs/mavlink.md). Parameters as for ``vehicles.quadrotor_participant`` (system_id, count,
position(s), yaw_deg, physics, mavlink, timeseries, realism, realism_overrides, battery,
faults), without a load, and ``carried_by``: the quadrotor whose cable-suspended load this
rover is (``load.body`` there); while carried the rover follows the load's state, refuses to
arm, and drives only once released and at rest (vehicles.rover_carried). Without
``carried_by`` every rover of the batch may be hooked at run time: it listens to
``hook/*`` (bridge.schemas.hook) and is carried, as above, from the report of a quadrotor
whose empty hook caught it (vehicles.hook) until it is set down free. A rover's battery
(``vehicles.battery``) draws its ``idle_current_a`` while armed. Of the realism models a
ground rover meets the command latency, the IMU noise and the motion capture
(``mocap/<name>``); thrust, drag, wind and the attitude estimate are quadrotor models and
do not act on it.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Sequence

import numpy as np

from bridge.geometry import quaternion_from_rotation, rotation_from_yaw
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.hook import HookReport, hook_key
from bridge.schemas.keys import mocap as mocap_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.mocap import MocapSample
from bridge.schemas.state import BodyState
from vehicles import rover
from vehicles.mav import VehicleSnapshot
from vehicles.mav.profile import ROVER
from vehicles.mav_group import MavlinkGroup
from vehicles.params import RoverOverrides, RoverParams, load_rover_params, substeps
from vehicles.batch import VehicleParams, battery_packs, open_series, read_batch, with_overrides
from vehicles.realism_models import RealismModels
from vehicles.records import RoverRecord
from vehicles.rover_carried import DETACHED, Carriage

GRAVITY = 9.81


@dataclasses.dataclass(frozen=True)
class Params(VehicleParams):
    """Scenario parameters of a rover participant (see vehicles.batch.VehicleParams)."""

    carried_by: str | None = param(None, ref="body", doc="the quadrotor whose load this rover starts as "
                                   "(its load.body names this rover; vehicles.rover_carried)")

    physics_table: typing.ClassVar[type] = RoverOverrides
    vehicle_kind: typing.ClassVar[str] = "rover"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.carried_by is not None and self.count != 1:
            raise ParamError("carried_by", "one rover is one load: give the carried rover its own "
                             f"participant (count = {self.count})")

    def physics_params(self) -> RoverParams:
        return with_overrides(load_rover_params(), self.physics)


class RoverParticipant:
    """A batch of rovers on the bus."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        batch = read_batch(context)
        self.names, self.system_ids = batch.names, batch.system_ids
        self.params = with_overrides(load_rover_params(), p.physics)
        self.dt_s = context.step_us * 1e-6
        substeps(self.dt_s, self.params.physics_rate_hz)
        self.state = rover.initial_rover_state(batch.positions, batch.yaw_rad)
        self.mav = MavlinkGroup(context, self.names, self.system_ids, ROVER, dict(p.mavlink))
        self.realism = RealismModels(p.realism_params(), batch.count, context.step_us, context.rng)
        self.publishes = ([state_key(n) for n in self.names] + [mocap_key(n) for n in self.names]
                          + self.mav.publishes)
        self.subscribes = self.mav.subscribes
        self.carriage = None
        if p.carried_by is not None:
            self.carriage = Carriage(p.carried_by, 0.5 * self.params.height_m, batch.positions[0])
            self.mav.endpoints[0].commander.arming_checks.append(self.carriage.arming_refusal)
            self.subscribes = {**self.subscribes, state_key(p.carried_by): BodyState.decode}
        # without carried_by: any quadrotor's empty hook may catch a rover of this batch
        self.hooks: list[Carriage | None] = [None] * batch.count
        self.picked_up_us: list[int | None] = [None] * batch.count
        if p.carried_by is None:
            self.subscribes = {**self.subscribes, hook_key.any: HookReport.decode}
            for i, endpoint in enumerate(self.mav.endpoints):
                endpoint.commander.arming_checks.append(functools.partial(self._hook_refusal, i))
        self.series = open_series(context, self.names, RoverRecord)
        self.distance = np.zeros(batch.count)
        self.battery = battery_packs(context, self.names, self.mav.endpoints[0].params.get("BAT1_N_CELLS"))

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        self.mav.receive(inbox, info.t_us)
        commands = self.mav.commands(info.t_us)
        armed = np.array([c.armed for c in commands])
        command = self.realism.delay(rover.RoverCommand(
            np.where(armed, [c.forward_accel_mps2 for c in commands], 0.0),
            np.where(armed, [c.turn_rate_radps for c in commands], 0.0),
        ))
        t_next = info.t_us + info.dt_us
        hooked = self._hooked(inbox, info.t_us) if self.carriage is None else {}
        if hooked:
            # hanging from a cable: no wheel turns, whatever was commanded
            held = np.zeros(len(self.names), dtype=bool)
            held[list(hooked)] = True
            command = rover.RoverCommand(np.where(held, 0.0, command.acceleration_m_s2),
                                         np.where(held, 0.0, command.turn_rate_rad_s))
        carried = self._carried(inbox, info.t_us)
        if carried is None:
            before = self.state.position
            self.state = rover.step(self.params, self.state, command, self.dt_s)
            # a disarmed rover brakes to rest
            speed = np.where(armed, self.state.speed_m_s, 0.0)
            self.state = dataclasses.replace(self.state, speed_m_s=speed)
            self.distance += np.linalg.norm(self.state.position - before, axis=1)
        else:
            # hanging from the cable: no wheel turns, whatever was commanded
            command = rover.RoverCommand(np.zeros(1), np.zeros(1))
        s = self.state
        half = 0.5 * s.heading_rad
        quats = np.stack((np.cos(half), np.zeros_like(half), np.zeros_like(half), np.sin(half)), axis=1)
        velocity = np.stack((s.speed_m_s * np.cos(s.heading_rad), s.speed_m_s * np.sin(s.heading_rad),
                             np.zeros_like(half)), axis=1)
        on_ground = np.ones(len(self.names), dtype=bool)
        if carried is not None:
            velocity = carried[1][None, :]
            on_ground[0] = not velocity.any()
        for i, load_velocity in hooked.items():
            velocity[i] = load_velocity
            on_ground[i] = not load_velocity.any()
        rates = np.stack((np.zeros_like(half), np.zeros_like(half), command.turn_rate_rad_s), axis=1)
        forces = np.stack((command.acceleration_m_s2, command.turn_rate_rad_s * s.speed_m_s,
                           np.full_like(half, GRAVITY)), axis=1)
        accel, gyro = self.realism.imu(forces, rates)
        if self.battery is not None:
            self.battery.step(t_next, self.dt_s, None, armed)
        snapshots = VehicleSnapshot.batch(s.position, velocity, quats, gyro, accel, on_ground,
                                          None if self.battery is None else self.battery.readings())
        for i, name in enumerate(self.names):
            yaw_rate = command.turn_rate_rad_s[i]
            body = BodyState(
                self.mav.profile.body_kind, t_next, s.position[i], velocity[i], quats[i],
                np.array([0.0, 0.0, yaw_rate]), np.zeros(3), bool(armed[i]), bool(on_ground[i]),
                self.system_ids[i],
            )
            self.context.publish(state_key(name), body.encode())
            if self.series:
                self.series[i].write((  # RoverRecord fields
                    t_next / 1e6, float(s.position[i, 0]), float(s.position[i, 1]),
                    float(s.heading_rad[i]), float(s.speed_m_s[i]),
                    float(command.acceleration_m_s2[i]), float(yaw_rate), bool(armed[i]),
                ))
        self.mav.report(t_next, snapshots)
        self._publish_mocap(t_next)

    def _carried(self, inbox, t_us: int) -> tuple[np.ndarray, np.ndarray] | None:
        """While carried: move the rover to the load's newest pose, return (position,
        velocity); None when the rover drives (never carried, or set down free)."""
        carriage = self.carriage
        if carriage is None or carriage.free:
            return None
        pose = carriage.pose(inbox.latest(state_key(carriage.carrier)), t_us)
        if pose is not None:
            self.state = dataclasses.replace(self.state, position=pose[0][None, :].copy(),
                                             speed_m_s=np.zeros(1))
        if carriage.free:
            return None  # set down: a normal rover from this step on
        return self.state.position[0], (np.zeros(3) if pose is None else pose[1])

    def _hooked(self, inbox, t_us: int) -> dict[int, np.ndarray]:
        """The rovers of the batch on a quadrotor's hook: each moved to its load's newest
        pose (vehicles.rover_carried.Carriage), index -> the load's velocity (m/s, ENU);
        a rover set down free drops out (it drives from this step on)."""
        reports = {item.key.rsplit("/", 1)[-1]: item.value for item in inbox.get(hook_key.any)}
        held: dict[int, np.ndarray] = {}
        positions = None
        for i, name in enumerate(self.names):
            carriage = self.hooks[i]
            if carriage is None or carriage.free:
                carrier = next((quad for quad, r in reports.items() if r.body == name and r.load_mode != DETACHED),
                               None)
                if carrier is None:
                    continue
                carriage = self.hooks[i] = Carriage(carrier, 0.5 * self.params.height_m, self.state.position[i])
                self.picked_up_us[i] = int(t_us)
            report = reports.get(carriage.carrier)
            pose = carriage.pose(report if report is not None and report.body == name else None, t_us)
            if pose is not None:
                positions = self.state.position.copy() if positions is None else positions
                positions[i] = pose[0]
            if not carriage.free:
                held[i] = np.zeros(3) if pose is None else pose[1]
        if positions is not None:
            speed = np.where([i in held for i in range(len(self.names))], 0.0, self.state.speed_m_s)
            self.state = dataclasses.replace(self.state, position=positions, speed_m_s=speed)
        return held

    def _hook_refusal(self, i: int) -> str | None:
        """Why rover i may not arm while on a hook (commander arming check), else None."""
        carriage = self.hooks[i]
        return None if carriage is None else carriage.arming_refusal()

    def _publish_mocap(self, t_us: int) -> None:
        s = self.state
        out = self.realism.mocap(t_us, s.position, rotation_from_yaw(s.heading_rad), None)
        if not out.fresh:
            return
        quats = quaternion_from_rotation(out.rotation)
        for i, name in enumerate(self.names):
            self.context.publish(mocap_key(name), MocapSample(out.t_us, t_us, out.position[i], quats[i]).encode())

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        vehicles = self.mav.summary()
        for i, name in enumerate(self.names):
            vehicles[name].update(
                final_position_m=[round(float(v), 6) for v in self.state.position[i]],
                distance_m=round(float(self.distance[i]), 6),
                realism=self.context.params.realism,
            )
            if self.battery is not None:
                vehicles[name]["battery"] = self.battery.summary(i)
        for i, carriage in enumerate(self.hooks):
            if carriage is not None:
                free_us = carriage.free_t_us
                vehicles[self.names[i]].update(carried_by=carriage.carrier, picked_up_s=self.picked_up_us[i] / 1e6,
                                               set_down_s=None if free_us is None else free_us / 1e6)
        if self.carriage is not None:
            free_us = self.carriage.free_t_us
            vehicles[self.names[0]].update(carried_by=self.carriage.carrier,
                                           set_down_s=None if free_us is None else free_us / 1e6)
        return {"vehicles": vehicles}

    def close(self) -> None:
        self.mav.close()
        for series in self.series or ():
            series.close()


def create(context: ParticipantContext) -> RoverParticipant:
    return RoverParticipant(context)
