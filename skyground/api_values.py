"""The schema of every bus key, for :meth:`skyground.api.Simulation.latest`: payload -> value.

Each key family of :mod:`bridge.schemas.keys` maps to the decoder of the schema its
payloads follow; MAVLink keys decode to the list of pymavlink messages of the payload.
A key of no known family reads as its raw bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bridge.inbox import Router
from bridge.schemas import keys
from bridge.schemas.coalition import CoalitionAssignment
from bridge.schemas.fmu import FmuOutputs
from bridge.schemas.mission_state import MissionState
from bridge.schemas.mocap import MocapSample
from bridge.schemas.net import GimbalReport, GraphReport, OpticalReport, PayloadRx, PayloadTx, RssReport
from bridge.schemas.relay_agent import RelayDecision, decode_move
from bridge.schemas.state import BodyState
from bridge.schemas.team import PhaseEvent, RoleAssignment
from bridge.schemas.udp import UdpDatagram, UdpPeers
from vehicles.mav.codec import new_parser, parse_datagram


def mavlink_messages(payload: bytes) -> list:
    """The pymavlink messages of one bus payload of MAVLink 2 frames."""
    return parse_datagram(new_parser(), payload).messages


# the first matching pattern decides: the UDP families before the plain MAVLink ones
_DECODERS: dict[str, Callable[[bytes], Any]] = {
    keys.mav_in_udp.any: UdpDatagram.decode,
    keys.mav_udp_peers.any: UdpPeers.decode,
    keys.mav_out.any: mavlink_messages,
    keys.mav_in.any: mavlink_messages,
    keys.state.any: BodyState.decode,
    keys.mocap.any: MocapSample.decode,
    keys.rss_key.any: RssReport.decode,
    keys.optical_key.any: OpticalReport.decode,
    keys.GRAPH_KEY: GraphReport.decode,
    keys.tx_key.any: PayloadTx.decode,
    keys.rx_key.any: PayloadRx.decode,
    keys.gimbal_key.any: GimbalReport.decode,
    keys.start_key.any: lambda payload: int(payload.decode()),
    keys.COALITION_KEY: CoalitionAssignment.decode,
    keys.ROLES_KEY: RoleAssignment.decode,
    keys.phase_key.any: PhaseEvent.decode,
    keys.mission_state_key.any: MissionState.decode,
    keys.fmu_key.any: FmuOutputs.decode,
    keys.decision_key.any: RelayDecision.decode,
    keys.move_key.any: decode_move,
}


class KeyDecoders:
    """Decoders by key, each key's decision cached (one per :class:`skyground.api.Simulation`)."""

    def __init__(self) -> None:
        self._router = Router(_DECODERS)

    def decode(self, key: str, payload: bytes) -> Any:
        """``payload`` of ``key`` decoded by its schema, or the bytes themselves."""
        hit = self._router.route(key)
        return payload if hit is None else hit[1](payload)
