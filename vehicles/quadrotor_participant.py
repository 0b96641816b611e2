"""Quadrotor participant: AscTec Hummingbird physics behind a PX4-SITL-like MAVLink endpoint.

One process may fly many quadrotors (``count``): their physics is stepped as one batch.
Each bus step: frames received -> endpoint -> FCU setpoint (roll, pitch, yaw rate,
thrust) -> physics over the step at ``physics_rate_hz`` -> telemetry, tlog, ``state/<name>``.

Scenario parameters
-------------------
system_id : int
    MAVLink system id of the first vehicle (the others count up). Default 1.
count : int
    Number of vehicles; names are ``<name>`` for one, ``<name>-<i>`` for several.
position : [x, y, z] or positions : [[x, y, z], ...]
    Start positions, m, ENU (z = 0: on the ground).
yaw_deg : float
    Start heading, deg, ENU (0 = east).
load : table
    Cable-suspended load: ``mass_kg``, ``cable_length_m``, ``position`` (start, m, ENU),
    and any other ``vehicles.params.LoadParams`` field; ``body`` names a rover of the
    scenario as the load (vehicles.load_table). The vehicle then has a cargo hook: the
    MAVLink command MAV_CMD_DO_GRIPPER (release) opens it and the load goes Detached
    (vehicles.mav.gripper, vehicles.load.release), from the step that received it.
hook : table
    An empty cargo hook instead of a load (vehicles.hook.HookTable): ``carryable`` (the
    bodies it may catch), ``cable_length_m``, ``reach_m``. The load row starts Detached;
    MAV_CMD_DO_GRIPPER grab catches a carryable body resting within reach (its
    ``state/<body>``), which becomes the load (vehicles.load.attach), Setup; release lets
    it go as above. Each step ``hook/<name>`` (bridge.schemas.hook) says which body the
    load is and its state; ``state/<name>`` and ``mocap/<name>`` carry no load until a
    body is caught. One hook holds a body at a time: a grab is denied a body another
    vehicle's hook holds (of this participant, as of this step; of another, as its
    ``hook/<quad>`` of the previous step says, vehicles.hook).
physics : table
    Overrides of ``vehicles.params.QuadrotorParams`` fields.
mavlink : table
    Overrides of the endpoint configuration (streams, home, params, signing, epoch_us).
realism : str
    Realism profile, ``ideal`` (default: no noise, no disturbance) or ``lab``
    (vehicles.realism, docs/vehicles.md "Realism models").
realism_overrides : table
    Fields of single models over the profile, e.g. ``{ wind = { mean_m_s = [1, 0, 0] } }``.
timeseries : bool
    Write ``<name>.csv`` (default true).
battery : table
    Model each vehicle's battery (``vehicles.battery.BatteryParams``; ``{}``: the
    Hummingbird's 3S 2.1 Ah pack), drained by the rotors' power; reported in SYS_STATUS and
    watched by the autopilot's battery failsafe. Absent (default): no battery.
faults : list of tables
    ``{ vehicle, at_s, battery_remaining }``: cut a vehicle's charge at a bus time.
physics_model : str
    ``native`` (default: :func:`vehicles.quadrotor.step` in this process) or ``fmu``: the
    same step inside the quadrotor FMU (vehicles.fmu.host, docs/fmi.md), stepped with fmpy.
fmu : str
    The quadrotor FMU for ``physics_model = "fmu"`` (``skyground fmu build quadrotor``);
    empty (default) builds it at start into a temporary folder.

Besides ``state/<name>`` (the exact state) every vehicle publishes ``mocap/<name>``
(bridge.schemas.mocap), the motion-capture samples a mission observes, at the profile's
rate, latency and noise.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bridge.geometry import euler_zxy_from_rotation, quaternion_from_rotation
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.hook import HookReport, hook_key
from bridge.schemas.keys import mocap as mocap_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.mocap import MocapSample
from bridge.schemas.state import BodyState
from vehicles import quadrotor
from vehicles.attitude_control import AttitudeCommand
from vehicles.hook import HookTable, within_reach
from vehicles.load import LoadMode, attach, initial_load_state, release
from vehicles.mav import VehicleSnapshot
from vehicles.batch import VehicleParams, battery_packs, open_series, read_batch, with_overrides
from vehicles.battery import rotor_power_w
from vehicles.mav.config import load_endpoint_config
from vehicles.mav.profile import QUADROTOR
from vehicles.mav_group import MavlinkGroup
from vehicles.load_table import LoadTable, check_hover
from vehicles.params import QuadrotorOverrides, QuadrotorParams, load_quadrotor_params, substeps
from vehicles.realism_models import RealismModels
from vehicles.records import QuadrotorRecord


@dataclasses.dataclass(frozen=True)
class Params(VehicleParams):
    """Scenario parameters of a quadrotor participant (see the module docstring)."""

    load: LoadTable | None = param(None, doc="a cable-suspended load under every vehicle")
    hook: HookTable | None = param(None, doc="an empty cargo hook on every vehicle, catching a carryable "
                                   "body at run time (vehicles.hook; instead of load)")
    physics_model: str = param("native", choices=("native", "fmu"),
                               doc="native: the physics in this process; fmu: inside the quadrotor FMU (docs/fmi.md)")
    fmu: str = param("", doc="quadrotor FMU file for physics_model = 'fmu' (empty: build it at start)")

    physics_table: typing.ClassVar[type] = QuadrotorOverrides
    vehicle_kind: typing.ClassVar[str] = "quadrotor"

    def __post_init__(self) -> None:
        super().__post_init__()
        rates = self.physics_params()
        if rates.physics_rate_hz % rates.attitude_rate_hz:
            name = "attitude_rate_hz" if "attitude_rate_hz" in self.physics else "physics_rate_hz"
            raise ParamError(f"physics.{name}", f"the attitude rate ({rates.attitude_rate_hz} Hz) must divide "
                             f"the physics rate ({rates.physics_rate_hz} Hz)")
        if self.load is not None:
            self.load.check(self.physics_params(), self.start_positions()[0])
        if self.hook is not None:
            if self.load is not None:
                raise ParamError("hook", "a vehicle starts with a load or with an empty hook, not both")
            if self.physics_model != "native":
                raise ParamError("hook", "hooking at run time acts on the native physics' load state "
                                 "(the FMU keeps its own): use physics_model = 'native'")
        if "MPC_THR_HOVER" not in self.mavlink.get("params", {}):  # else the scenario set it
            hover = next(spec for spec in load_endpoint_config(self.system_id, self.vehicle_kind).params
                         if spec.name == "MPC_THR_HOVER")
            # an empty hook: the vehicle must also hover with what it may catch
            load = self.load if self.hook is None else self.hook.heaviest()
            check_hover(load_quadrotor_params(), self.physics, load, (hover.minimum, hover.maximum))

    def physics_params(self) -> QuadrotorParams:
        return with_overrides(load_quadrotor_params(), self.physics)

    def ground_m(self) -> float:
        return float(self.physics.get("ground_height_m", load_quadrotor_params().ground_height_m))

    def airframe_limits(self) -> dict[str, float]:
        """MPC_TILTMAX_AIR up to the attitude controller's own limit (``max_tilt_rad``, 45 deg
        for the Hummingbird): a larger tilt limit would be clipped by the physics."""
        physics = self.physics_params()
        return {"MPC_TILTMAX_AIR": round(math.degrees(physics.max_tilt_rad), 2)}


class QuadrotorParticipant:
    """A batch of quadrotors on the bus (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        batch = read_batch(context)
        self.names, self.system_ids, count = batch.names, batch.system_ids, batch.count
        params = p.physics_params()
        self.params = params
        self.dt_s = context.step_us * 1e-6
        substeps(self.dt_s, params.physics_rate_hz)  # refuses a bus step the physics can't divide
        positions, yaw = batch.positions, batch.yaw_rad
        self.load_params = None
        load_state = None
        carried = 0.0
        if p.load is not None:
            load_position = np.asarray(p.load.position, dtype=float)
            self.load_params = p.load.load_params()
            carried = self.load_params.mass_kg
            load_positions = np.broadcast_to(load_position, (count, 3)) + (positions - positions[0])
            load_state = initial_load_state(self.load_params, positions, load_positions,
                                            params.ground_height_m)
        self.hook = p.hook
        self.hooked = [""] * count                  # the body each row's load is ("" none yet)
        self._hooked_from_us: list[int | None] = [None] * count  # first state stamp with it
        self._bodies: dict[str, BodyState | None] = {}
        self._held_elsewhere: dict[str, str] = {}  # another participant's quadrotor -> the body its hook holds
        if p.hook is not None:
            self.load_params = p.hook.load_params()
            # the empty row rests on the ground below the vehicle, Detached: it exerts nothing
            parked = positions.copy()
            parked[:, 2] = params.ground_height_m + self.load_params.radius_m
            load_state = initial_load_state(self.load_params, positions, parked, params.ground_height_m,
                                            attached=np.zeros(count, dtype=bool))
        self.state = quadrotor.initial_state(params, positions, yaw=yaw, load=load_state)
        self.fmu = None
        if p.physics_model == "fmu":
            self.fmu = _fmu_physics(p, self.names, params, self.load_params, positions, yaw,
                                    None if load_state is None else load_state.position)
            self.state = self.fmu.state()
        self.realism_name = p.realism
        self.realism = RealismModels(p.realism_params(), count, context.step_us, context.rng)
        self.load_transitions = LoadTransitions(self.names, None if load_state is None else load_state.mode)
        mavlink = dict(p.mavlink)
        mav_params = dict(mavlink.get("params", {}))
        hover = (params.mass_kg + carried) * params.gravity_m_s2 / params.max_total_thrust_n
        mav_params.setdefault("MPC_THR_HOVER", round(float(hover), 4))
        mavlink["params"] = mav_params
        # the hook acts on the native physics' load state (the FMU keeps its own)
        hook = (p.load is not None or p.hook is not None) and self.fmu is None
        self.mav = MavlinkGroup(context, self.names, self.system_ids, QUADROTOR, mavlink,
                                p.airframe_limits(), grippers=hook)
        self.publishes = ([state_key(n) for n in self.names] + [mocap_key(n) for n in self.names]
                          + self.mav.publishes)
        self.subscribes = self.mav.subscribes
        if p.hook is not None:
            for i, endpoint in enumerate(self.mav.endpoints):
                endpoint.gripper.fit_empty(functools.partial(self._reach, i))
            self.publishes += [hook_key(n) for n in self.names]
            self.subscribes = {**self.subscribes, **{state_key(b): BodyState.decode for b in p.hook.carryable},
                               hook_key.any: HookReport.decode}
        self.series = open_series(context, self.names, QuadrotorRecord)
        self.max_altitude = np.full(count, -np.inf)
        self.armed_steps = np.zeros(count, dtype=int)
        self.battery = battery_packs(context, self.names, self.mav.endpoints[0].params.get("BAT1_N_CELLS"))

    def _command(self, t_us: int) -> AttitudeCommand:
        commands = self.mav.commands(t_us)
        command = AttitudeCommand(
            roll_rad=np.array([c.roll_rad for c in commands]),
            pitch_rad=np.array([c.pitch_rad for c in commands]),
            yaw_rate_rad_s=np.array([c.yaw_rate_radps for c in commands]),
            thrust_n=np.array([c.thrust_normalized for c in commands]) * self.params.max_total_thrust_n,
            armed=np.array([c.armed for c in commands]),
            body_rate_rad_s=_body_rates(commands),
        )
        return self.realism.command(t_us, command)  # latency, thrust-map error, battery sag

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        if self.hook is not None:
            for body in self.hook.carryable:
                self._bodies[body] = inbox.latest(state_key(body), self._bodies.get(body))
            self._read_other_hooks(inbox)
        self.mav.receive(inbox, info.t_us)
        self._release_loads()
        if self.hook is not None:
            self._attach_caught(info.t_us, info.t_us + info.dt_us)
        command = self._command(info.t_us)
        external = self.realism.external_force(self.state)
        if self.fmu is None:
            self.state = quadrotor.step(self.params, self.state, command, self.dt_s,
                                        load_params=self.load_params, external=external)
        else:
            self.state = self.fmu.step(info.step, info.t_us, self.dt_s, command, external)
        t_next = info.t_us + info.dt_us
        s = self.state
        quats = quaternion_from_rotation(s.rotation)
        accel, gyro = self.realism.imu(quadrotor.specific_force_body(self.params, s), s.angular_rate)
        if self.battery is not None:
            self.battery.step(t_next, self.dt_s, rotor_power_w(self.battery.params, command.thrust_n),
                              command.armed)
        snapshots = VehicleSnapshot.batch(s.position, s.velocity, quats, gyro, accel, s.on_ground,
                                          None if self.battery is None else self.battery.readings())
        self.mav.report(t_next, snapshots)
        self._publish_states(t_next, command, quats)
        self._publish_mocap(t_next, quats)
        if s.load is not None:
            self.load_transitions.observe(t_next, s.load.mode)
        self.max_altitude = np.maximum(self.max_altitude, s.position[:, 2])
        self.armed_steps += command.armed

    def _release_loads(self) -> None:
        """Detach the loads whose hook a DO_GRIPPER release opened (vehicles.load.release)."""
        load = self.state.load
        if load is None or self.fmu is not None:
            return
        opened = np.array([endpoint.gripper.released for endpoint in self.mav.endpoints])
        opened &= load.mode != LoadMode.DETACHED
        if opened.any():
            self.state = dataclasses.replace(self.state, load=release(load, opened))

    def _read_other_hooks(self, inbox) -> None:
        """The bodies other participants' hooks hold, from their newest ``hook/<quad>`` reports
        (published at the end of the previous step): a named body not Detached is held."""
        for item in inbox.get(hook_key.any):
            quad = item.key.rsplit("/", 1)[-1]
            report = item.value
            if quad in self.names or not isinstance(report, HookReport):
                continue
            if report.body and report.load_mode != LoadMode.DETACHED:
                self._held_elsewhere[quad] = report.body
            else:
                self._held_elsewhere.pop(quad, None)

    def _reach(self, i: int, t_us: int) -> tuple[str | None, str]:
        """What vehicle i's empty hook would catch now (vehicles.hook.within_reach): not a body
        another of this participant's hooks holds (a grab earlier in this step counts), nor
        one another participant's hook reported held."""
        grippers = [endpoint.gripper for endpoint in self.mav.endpoints]
        taken = {g.body for j, g in enumerate(grippers) if j != i and g.holding and g.body}
        taken |= set(self._held_elsewhere.values())
        return within_reach(self.hook, self.load_params, self.state.position[i], self._bodies, taken)

    def _attach_caught(self, t_us: int, t_next_us: int) -> None:
        """Attach the bodies the hooks caught this step (vehicles.load.attach): each load
        starts at its body's attachment point, in Setup."""
        grippers = [endpoint.gripper for endpoint in self.mav.endpoints]
        caught = np.array([g.holding and g.grabbed_us == t_us for g in grippers])
        if not caught.any():
            return
        points = self.state.load.position.copy()
        for i in np.flatnonzero(caught).tolist():
            body = grippers[i].body
            points[i] = np.asarray(self._bodies[body].position, dtype=float) + [0.0, 0.0, self.load_params.radius_m]
            self.hooked[i], self._hooked_from_us[i] = body, t_next_us
        self.state = dataclasses.replace(self.state, load=attach(self.state.load, caught, points))

    def _carries(self, i: int) -> bool:
        """Whether row i's load is a body (a load table, or a caught body since)."""
        return self.state.load is not None and (self.hook is None or bool(self.hooked[i]))

    def _publish_states(self, t_us: int, command: AttitudeCommand, quats: np.ndarray) -> None:
        s, load = self.state, self.state.load
        for i, name in enumerate(self.names):
            carries = self._carries(i)
            body = BodyState(
                self.mav.profile.body_kind, t_us, s.position[i], s.velocity[i], quats[i],
                s.angular_rate[i], s.acceleration[i], bool(command.armed[i]),
                bool(s.on_ground[i]), self.system_ids[i],
                load_position=load.position[i] if carries else None,
                load_velocity=load.velocity[i] if carries else None,
                load_mode=int(load.mode[i]) if carries else -1,
                cable_tension_n=float(load.tension_n[i]) if carries else 0.0,
            )
            self.context.publish(state_key(name), body.encode())
            if self.hook is not None:
                self.context.publish(hook_key(name), HookReport(t_us, self.hooked[i], int(load.mode[i]),
                                                                load.position[i], load.velocity[i]).encode())
        if self.series:
            # the CSV rows wait until the done is sent (states and commands are not mutated)
            self.context.defer(functools.partial(self._write_series, t_us, s, command))

    def _publish_mocap(self, t_us: int, true_quats: np.ndarray) -> None:
        s = self.state
        load = None if s.load is None else s.load.position
        out = self.realism.mocap(t_us, s.position, s.rotation, load)
        if not out.fresh:
            return
        # the exact attitude (no mocap noise) is the state's: its quaternions are at hand
        quats = true_quats if out.rotation is s.rotation else quaternion_from_rotation(out.rotation)
        for i, name in enumerate(self.names):
            seen = out.load_position is not None and self._load_seen(i, out.t_us)
            sample = MocapSample(out.t_us, t_us, out.position[i], quats[i], out.load_position[i] if seen else None)
            self.context.publish(mocap_key(name), sample.encode())

    def _load_seen(self, i: int, sample_us: int) -> bool:
        """Whether the mocap sample of ``sample_us`` shows row i's load: always for a load
        table; for a hook, from the first state stamped after the catch (the mocap's
        latency still delivers older samples of the empty hook)."""
        if self.hook is None:
            return True
        since = self._hooked_from_us[i]
        return since is not None and sample_us >= since

    def _write_series(self, t_us: int, s: quadrotor.QuadrotorState, command: AttitudeCommand) -> None:
        load = s.load
        # the arrays as Python lists (CSV cells, the flags as 1 and 0), one QuadrotorRecord row per vehicle
        roll, pitch, yaw = (angle.tolist() for angle in euler_zxy_from_rotation(s.rotation))
        position, velocity = s.position.tolist(), s.velocity.tolist()
        thrust, armed = command.thrust_n.tolist(), command.armed.astype(int).tolist()
        on_ground = s.on_ground.astype(int).tolist()
        if load is not None:
            load_position, load_mode, tension = load.position.tolist(), load.mode.tolist(), load.tension_n.tolist()
        t_s = t_us / 1e6
        for i, series in enumerate(self.series):
            carries = self._carries(i)
            series.write((
                t_s, *position[i], *velocity[i], roll[i], pitch[i], yaw[i], thrust[i], armed[i],
                on_ground[i], *(load_position[i] if carries else (np.nan,) * 3),
                load_mode[i] if carries else -1, tension[i] if carries else 0.0,
            ))

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        vehicles = self.mav.summary()
        for i, name in enumerate(self.names):
            vehicles[name].update(
                final_position_m=[round(float(v), 6) for v in self.state.position[i]],
                # None when no step ran (a stop while the participants started)
                max_altitude_m=round(float(self.max_altitude[i]), 6) if info.step else None,
                armed_time_s=round(float(self.armed_steps[i] * self.dt_s), 6),
                realism=self.realism_name,
            )
            if self.realism.params.thrust.enabled:
                vehicles[name]["thrust_gain"] = round(float(self.realism.thrust_gains[i]), 6)
            if self.state.load is not None:
                vehicles[name]["load_transitions"] = self.load_transitions.summary(i)
                gripper = self.mav.endpoints[i].gripper
                released_us = gripper.released_us
                if self.hook is not None:
                    vehicles[name].update(hooked_body=self.hooked[i] or None, load_grabbed_s=(
                        None if gripper.grabbed_us is None else gripper.grabbed_us / 1e6))
                if released_us is not None:
                    vehicles[name].update(load_released_s=released_us / 1e6, load_final_position_m=[
                        round(float(v), 6) for v in self.state.load.position[i]])
            if self.battery is not None:
                vehicles[name]["battery"] = self.battery.summary(i)
        return {"vehicles": vehicles}

    def close(self) -> None:
        if self.fmu is not None:
            self.fmu.close()
        self.mav.close()
        for series in self.series or ():
            series.close()


def _fmu_physics(p: Params, names, params, load_params, positions, yaw, load_positions):
    """The quadrotor FMUs that step this batch's physics (vehicles.fmu.host)."""
    from vehicles.fmu.host import FmuQuadrotor

    if "configuration" in p.physics:
        raise ParamError("physics.configuration", "not an FMU parameter: use physics_model = 'native'")
    return FmuQuadrotor(Path(p.fmu) if p.fmu else None, names, params, load_params, positions, yaw,
                        load_positions)


def _body_rates(commands) -> np.ndarray | None:
    """Rate-mode setpoints Omega_cmd, (N, 3) with NaN rows in attitude mode; None if no row is."""
    if all(c.body_rate_radps is None for c in commands):
        return None
    nan = (np.nan, np.nan, np.nan)
    return np.array([nan if c.body_rate_radps is None else c.body_rate_radps for c in commands], dtype=float)


class LoadTransitions:
    """The load automaton's own mode changes, as the physics made them (bus-step resolution).

    The mission reports when its guards fired; this reports when the cable went taut and
    the load left the ground, so the two can be set side by side (summary.json).
    """

    MAX_LISTED = 100  # transitions listed per vehicle; the count covers all of them

    def __init__(self, names: Sequence[str], modes: np.ndarray | None) -> None:
        self.names = list(names)
        self._last = None if modes is None else modes.copy()
        self._events: list[list[tuple[float, int, int]]] = [[] for _ in self.names]
        self._counts = [0] * len(self.names)

    def observe(self, t_us: int, modes: np.ndarray) -> None:
        changed = np.flatnonzero(modes != self._last)
        for i in changed.tolist():
            self._counts[i] += 1
            if len(self._events[i]) < self.MAX_LISTED:
                self._events[i].append((t_us / 1e6, int(self._last[i]), int(modes[i])))
        if changed.size:
            self._last = modes.copy()

    def summary(self, i: int) -> dict:
        """First entry into each mode, the count and the listed changes of vehicle i."""
        events = self._events[i]
        first = {}
        for t_s, _, to in events:
            first.setdefault(LoadMode(to).name.lower(), round(t_s, 6))
        return {
            "first_s": first,
            "count": self._counts[i],
            "changes": [{"t_s": round(t, 6), "from": LoadMode(a).name, "to": LoadMode(b).name}
                        for t, a, b in events],
        }


def create(context: ParticipantContext) -> QuadrotorParticipant:
    return QuadrotorParticipant(context)
