"""In-process closed loop of the lift mission: the bus's data path without the bus.

The vehicle side mirrors ``vehicles.quadrotor_participant`` step for step (MAVLink frames
into a :class:`vehicles.mav.VehicleEndpoint`, its active command mapped to the FCU setpoint
with thrust_n = thrust_normalized * max_total_thrust_n, :func:`vehicles.quadrotor.step`
with the cable-suspended load, telemetry out); the mission side is the same
:class:`mission.lift.client.LiftClient` the bus participant runs. The lockstep delivery
rule is kept: what either side produces at step k reaches the other at step k+1, so the
state at t_{k+1} is seen by the mission at step k+1 and its command acts from t_{k+2}.
Used by the tests (fast tuning) and by :mod:`mission.lift.bench` as the baseline.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from bridge.schemas.state import BodyKind, BodyState
from mission.lift.client import ClientConfig, LiftClient, LogRow
from mission.lift.params import LiftParams, load_params
from vehicles import quadrotor
from vehicles.attitude_control import AttitudeCommand
from vehicles.load import initial_load_state
from vehicles.mav import VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.params import load_load_params, load_quadrotor_params


@dataclass(frozen=True)
class HarnessSetup:
    """The Experiment-1 rig of Sec. 2.6.2-2.6.3.

    Attributes
    ----------
    quad_position : tuple of float
        Start of the quadrotor on the ground, m, ENU.
    load_position : tuple of float
        Start of the load centre, m, ENU (r_l0).
    load_mass_kg, cable_length_m : float
        True load mass and cable length (the vehicle's; the mission may not know them).
    duration_s : float
        Simulated time, s.
    step_s : float
        Bus step, s.
    """

    quad_position: tuple[float, float, float] = (-0.5, 0.5, 0.0)
    load_position: tuple[float, float, float] = (0.0, 0.0, 0.038)
    load_mass_kg: float = 0.178
    cable_length_m: float = 1.0
    duration_s: float = 20.0
    step_s: float = 0.01


def run_closed_loop(experiment: str, setup: HarnessSetup = HarnessSetup(),
                    params: LiftParams | None = None, client_config: ClientConfig | None = None,
                    ) -> tuple[list[LogRow], LiftClient]:
    """Fly ``experiment`` (a name in lift.toml) in process; return the mission's log rows."""
    params = params or load_params()
    qp = load_quadrotor_params()
    lp = dataclasses.replace(load_load_params(), mass_kg=setup.load_mass_kg,
                             cable_length_m=setup.cable_length_m)
    q0 = np.array([setup.quad_position], dtype=float)
    load = initial_load_state(lp, q0, np.array([setup.load_position], dtype=float), qp.ground_height_m)
    state = quadrotor.initial_state(qp, q0, load=load)
    config = client_config or ClientConfig(target_system=1, max_total_thrust_n=qp.max_total_thrust_n,
                                           step_s=setup.step_s)
    client = LiftClient(params, params.experiments[experiment], config)
    endpoint = VehicleEndpoint(load_endpoint_config(config.target_system, "quadrotor"))
    dt_us = round(setup.step_s * 1e6)
    to_vehicle: list[bytes] = []
    to_mission = b""
    body: BodyState | None = None
    rows: list[LogRow] = []
    for k in range(round(setup.duration_s / setup.step_s)):
        t_us = k * dt_us
        # vehicle participant, step k: inbox = the mission's frames of step k-1
        for frame in to_vehicle:
            endpoint.receive(frame, t_us, "bus")
        c = endpoint.active_command(t_us)
        cmd = AttitudeCommand(np.array([c.roll_rad]), np.array([c.pitch_rad]), np.array([c.yaw_rate_radps]),
                              np.array([c.thrust_normalized * qp.max_total_thrust_n]), np.array([c.armed]))
        state = quadrotor.step(qp, state, cmd, setup.step_s, load_params=lp)
        quat = quadrotor.quaternion_from_rotation(state.rotation)[0]
        force = quadrotor.specific_force_body(qp, state)[0]
        endpoint.update(t_us + dt_us, VehicleSnapshot(state.position[0], state.velocity[0], quat,
                                                      state.angular_rate[0], force,
                                                      landed=bool(state.on_ground[0])))
        vehicle_out = b"".join(endpoint.drain())
        new_body = BodyState(BodyKind.QUADROTOR, t_us + dt_us, state.position[0], state.velocity[0], quat,
                             state.angular_rate[0], state.acceleration[0], bool(c.armed),
                             bool(state.on_ground[0]), config.target_system,
                             load_position=state.load.position[0], load_velocity=state.load.velocity[0],
                             load_mode=int(state.load.mode[0]), cable_tension_n=float(state.load.tension_n[0]))
        # mission participant, step k: inbox = the vehicle's state and frames of step k-1
        frames, row = client.step(t_us, body, to_mission)
        if row is not None:
            rows.append(row)
        to_vehicle, to_mission, body = frames, vehicle_out, new_body
    return rows, client
