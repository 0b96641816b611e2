"""The static sensor's side of the data mule (Sec. 4.3): it holds data and uploads it over optical.

The sensor stores ``data_bytes`` (50 MB by default). When an upload request from the mule
arrives (``net/rx/<node>``, a small payload sent by the mule over the optical uplink),
it hands its radio the data as ``chunk_bytes`` chunks, from the first chunk the mule is
missing, as reliable optical payloads to the mule (``net/tx/<node>``); the channel
service carries them at the link's (4.9) bit rate while the link is up. A repeated
request (the mule lost chunks, e.g. the link broke for longer than the channel's TTL)
restarts the sending from the chunk it names.

The body: with ``body = true`` this participant also publishes the node's ``state/<node>``
(a fixed node, as vehicles.fixed_participant does), at ``position`` or, with
``placement = "sweep"``, at the seed's draw of :mod:`mission.datamule.placement` (the
fixed-node participant cannot draw per-seed positions yet).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from bridge.inbox import Inbox
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import rx_key, tx_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.net import Medium, PayloadRx, PayloadTx
from bridge.schemas.state import BodyKind, BodyState
from mission.datamule.placement import draw_placement

REQUEST = b"DMREQ"
_REQUEST = struct.Struct("<I")          # first chunk wanted
CHUNK = struct.Struct("<IIQ")           # index, chunk count, total bytes of the data


def encode_request(first_chunk: int) -> bytes:
    return REQUEST + _REQUEST.pack(first_chunk)


def decode_request(payload: bytes) -> int | None:
    """The first chunk a request asks for, or None when the payload is not a request."""
    if not payload.startswith(REQUEST) or len(payload) != len(REQUEST) + _REQUEST.size:
        return None
    return _REQUEST.unpack_from(payload, len(REQUEST))[0]


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the sensor node's data side."""

    node: str = param(ref="body", doc="the sensor's radio node (its body)")
    mule: str = param(ref="body", doc="the data mule's node: the destination of the upload")
    data_bytes: int = param(50_000_000, unit="B", gt=0, doc="data stored on the sensor (Sec. 4.3: bulk transfer)")
    chunk_bytes: int = param(1_000_000, unit="B", gt=0, doc="payload size on the link of each chunk")
    body: bool = param(False, doc="also publish the node's state (a fixed sensor node)")
    position: tuple[float, float, float] = param((3.0, -2.0, 0.0), unit="m",
                                                 doc="node position with body = true, ENU (Sec. 4.3.4, first set)")
    placement: str = param("fixed", choices=("fixed", "sweep"),
                           doc="sweep: the node at the seed's draw of mission.datamule.placement")
    pad: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m",
                                            doc="the mule's pad, origin of the sweep draw")

    def provides(self, name: str) -> dict[str, set]:
        return {"body": {self.node}} if self.body else {}

    def __post_init__(self) -> None:
        if self.placement == "sweep" and not self.body:
            raise ParamError("placement", "sweep places the node's body: needs body = true")
        if self.chunk_bytes > self.data_bytes:
            raise ParamError("chunk_bytes", f"exceeds data_bytes ({self.data_bytes})")


class SensorStore:
    """The sensor node's data and its upload (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.tx, self.rx = tx_key(p.node), rx_key(p.node)
        self.state_key = state_key(p.node)
        self.publishes = (self.tx, self.state_key) if p.body else (self.tx,)
        self.subscribes = {self.rx: PayloadRx.decode}
        self.chunks = -(-p.data_bytes // p.chunk_bytes)
        if p.placement == "sweep":
            self.position = draw_placement(context.seed, p.pad).sensor
        else:
            self.position = np.asarray(p.position, dtype=float)
        self.message_id = 0
        self.requests: list[tuple[float, int]] = []
        self.chunks_sent = 0
        self.bytes_sent = 0

    def _chunk_size(self, index: int) -> int:
        p = self.p
        return min(p.chunk_bytes, p.data_bytes - index * p.chunk_bytes)

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        if self.p.body:
            body = BodyState(BodyKind.SENSOR, info.t_us + info.dt_us, self.position, on_ground=True)
            self.context.publish(self.state_key, body.encode())
        for rx in inbox.values(self.rx):
            first = decode_request(rx.payload)
            if first is None or rx.src != self.p.mule:
                continue
            self.requests.append((info.t_us / 1e6, first))
            for index in range(min(first, self.chunks), self.chunks):
                size = self._chunk_size(index)
                header = CHUNK.pack(index, self.chunks, self.p.data_bytes)
                tx = PayloadTx(self.message_id, self.p.mule, Medium.OPTICAL, header, size_bytes=size)
                self.context.publish(self.tx, tx.encode())
                self.message_id += 1
                self.chunks_sent += 1
                self.bytes_sent += size

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        return {
            "node": self.p.node,
            "position_m": [round(float(v), 6) for v in self.position],
            "data_bytes": self.p.data_bytes,
            "chunks": self.chunks,
            "requests": [{"t_s": t, "first_chunk": c} for t, c in self.requests],
            "chunks_sent": self.chunks_sent,
            "bytes_handed_to_radio": self.bytes_sent,
        }


def create(context: ParticipantContext) -> SensorStore:
    return SensorStore(context)
