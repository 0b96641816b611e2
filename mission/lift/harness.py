"""In-process closed loop of the lift mission: the bus's data path without the bus.

The vehicle side is the real ``vehicles.quadrotor_participant`` (created as the runner
creates it, stepped directly); the mission side is the same
:class:`mission.lift.client.LiftClient` the bus participant runs. The lockstep delivery
rule is kept: what either side produces at step k reaches the other at step k+1, so the
state at t_{k+1} is seen by the mission at step k+1 and its command acts from t_{k+2}.
Used by the tests (fast tuning) and by :mod:`mission.lift.bench` as the baseline.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from bridge.participant import StepInfo, in_process
from bridge.schemas.clock import Message
from bridge.schemas.keys import mav_in, mav_out
from bridge.schemas.keys import state as state_topic
from bridge.schemas.state import BodyState
from mission.lift.client import ClientConfig, LiftClient, LogRow
from mission.lift.params import LiftParams, load_params
from vehicles import quadrotor_participant
from vehicles.params import load_quadrotor_params

VEHICLE = "quad1"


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
    config = client_config or ClientConfig(target_system=1, max_total_thrust_n=qp.max_total_thrust_n,
                                           step_s=setup.step_s)
    client = LiftClient(params, params.experiments[experiment], config)
    dt_us = round(setup.step_s * 1e6)
    vehicle_params = {
        "system_id": config.target_system,
        "position": list(setup.quad_position),
        "load": {"mass_kg": setup.load_mass_kg, "cable_length_m": setup.cable_length_m,
                 "position": list(setup.load_position)},
        "timeseries": False,
    }
    state_key, out_key = state_topic(VEHICLE), mav_out(config.target_system)
    rows: list[LogRow] = []
    with tempfile.TemporaryDirectory() as tmp:
        context, vehicle = in_process(quadrotor_participant, VEHICLE, vehicle_params, Path(tmp), dt_us)
        to_vehicle: list[Message] = []
        to_mission = b""
        body: BodyState | None = None
        try:
            for k in range(round(setup.duration_s / setup.step_s)):
                t_us = k * dt_us
                # vehicle participant, step k: inbox = the mission's frames of step k-1
                vehicle.step(StepInfo(k, t_us, dt_us), to_vehicle)
                new_body, vehicle_out = body, b""
                for _, key, payload in context.take_outbox()[2]:
                    if key == state_key:
                        new_body = BodyState.decode(payload)
                    elif key == out_key:
                        vehicle_out = payload
                context.run_deferred()
                # mission participant, step k: inbox = the vehicle's state and frames of step k-1
                frames, row = client.step(t_us, body, to_mission)
                if row is not None:
                    rows.append(row)
                to_vehicle = [Message("lift", k, mav_in(config.target_system), b"".join(frames))] if frames else []
                to_mission, body = vehicle_out, new_body
        finally:
            vehicle.close()
    return rows, client
