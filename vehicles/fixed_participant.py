"""Fixed node participant: a base station or static sensor node publishing its state.

Parameters (:class:`Params`): ``kind`` ("base_station" or "sensor"), ``position`` [x, y, z]
(m, ENU) or ``positions`` with ``count``. No MAVLink: fixed nodes carry radios, not autopilots.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyKind, BodyState
from vehicles.fixed_node import NodeKind, initial_fixed_state
from vehicles.batch import PlacementParams, body_names

_KINDS = {NodeKind.BASE_STATION: BodyKind.BASE_STATION, NodeKind.SENSOR: BodyKind.SENSOR}


@dataclass(frozen=True)
class Params(PlacementParams):
    """Scenario parameters of fixed nodes (see vehicles.batch.PlacementParams)."""

    kind: str = param("sensor", choices=tuple(k.value for k in NodeKind), doc="base station or static sensor node")

    def provides(self, name: str) -> dict[str, set]:
        return {"body": set(body_names(name, self.count))}


class FixedParticipant:
    """Fixed nodes on the bus."""

    subscribes: tuple[str, ...] = ()

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        self.kind = _KINDS[NodeKind(p.kind)]
        self.names = body_names(context.name, p.count)
        self.state = initial_fixed_state(p.start_positions())
        self.publishes = [state_key(n) for n in self.names]

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        t_next = info.t_us + info.dt_us
        for i, name in enumerate(self.names):
            body = BodyState(self.kind, t_next, self.state.position[i], on_ground=True)
            self.context.publish(state_key(name), body.encode())

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        return {"nodes": {n: self.state.position[i].tolist() for i, n in enumerate(self.names)}}

    def close(self) -> None:
        pass


def create(context: ParticipantContext) -> FixedParticipant:
    return FixedParticipant(context)
