"""A quadrotor participant and a MAVLink client stepped together in one process."""

from __future__ import annotations

from bridge.participant import StepInfo, in_process
from bridge.schemas.clock import Message
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyState
from vehicles import quadrotor_participant
from vehicles.mav.client import VehicleClient

STEP_US = 10_000


def fly(tmp_path, client: VehicleClient, steps: int, plan, params: dict | None = None) -> list[BodyState]:
    """Step a quadrotor participant ``quad1`` (``params`` added to its own) and ``client`` in
    lockstep: what either sends at step k the other gets at step k+1. ``plan(info, client)``
    runs after the client's receive. Returns the vehicle's published states."""
    quad = in_process(quadrotor_participant, "quad1", {"system_id": client.target_system, "timeseries": False,
                                                        **(params or {})}, tmp_path, STEP_US)
    to_vehicle: list[Message] = []
    to_client, states = b"", []
    try:
        for k in range(steps):
            info = StepInfo(k, k * STEP_US, STEP_US)
            quad.step(info, to_vehicle)
            out = quad.context.take_outbox()[2]
            quad.context.run_deferred()
            client.receive(to_client, info.t_us)
            plan(info, client)
            frames = client.take_frames()
            to_vehicle = [Message("mission", k, client.in_key, frames)] if frames else []
            to_client = b"".join(payload for _, key, payload in out if key == client.out_key)
            states += [BodyState.decode(payload) for _, key, payload in out if key == state_key("quad1")]
    finally:
        quad.close()
    return states
