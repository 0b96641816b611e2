"""The sensor's side of the data mule (Sec. 4.3): it holds data, senses more, and uploads it over optical.

The sensor stores ``data_bytes`` (50 MB by default) and, with ``data_rate_bps`` > 0, senses:
its store grows by ``data_rate_bps / 8`` bytes per second of sensing, from the sensing
start (``sensing_start_s``, or a phase event of another participant, ``start_after``,
whichever is later) for ``sensing_s`` (or to the end of the run). A sensing sensor
announces its ``sensor`` phase on ``mission/<participant>/phase``
(:class:`bridge.schemas.team.PhaseEvent`): ``started`` when sensing begins, ``done``
{``bytes_sensed``} when it ends, ``failed`` {``reason``} when the phase it waits for
(``start_after``) failed instead (:mod:`mission.kit.handoff`): it never senses then.

Upload. When an upload request from the mule arrives (``net/rx/<node>``, a small payload
sent by the mule over the optical uplink), it hands its radio the data as
``chunk_bytes`` chunks, from the first chunk the mule is missing, as reliable optical
payloads to the mule (``net/tx/<node>``); the channel service carries them at the link's
(4.9) bit rate while the link is up. A repeated request (the mule lost chunks, e.g. the
link broke for longer than the channel's TTL) restarts the sending from the chunk it names.

What is uploaded: the store as it is at the *first* request (the snapshot); what the sensor
senses afterwards stays on it for a later visit (``bytes_left_on_sensor``). Every chunk's
header announces the total, so the mule knows when it holds all of it, and a repeated
request re-sends chunks of the same snapshot: a store that kept appending while it
uploaded would have no end the mule could reach while the sensor senses, and a chunk
re-sent after a loss would no longer be the chunk that was lost. A request while the store
is still empty (sensing not begun) is not answered; the mule asks again.

The body: with ``body = true`` this participant also publishes the node's ``state/<node>``
(a fixed node, as vehicles.fixed_participant does), at ``position`` or, with
``placement = "sweep"``, at the seed's draw of :mod:`mission.datamule.placement` (the
fixed-node participant cannot draw per-seed positions yet). A sensor on a rover has
``body = false``: the rover's own participant publishes ``state/<rover>``, the node is the
rover's name.
"""

from __future__ import annotations

import math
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
from bridge.schemas.team import phase_key
from mission.datamule.placement import draw_placement
from mission.kit.handoff import HandOff, StartAfter, publish_phase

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

    node: str = param(ref="body", doc="the sensor's radio node (its body: a fixed node or a rover)")
    mule: str = param(ref="body", doc="the data mule's node: the destination of the upload")
    data_bytes: int = param(50_000_000, unit="B", ge=0, doc="data stored on the sensor at the start (Sec. 4.3: bulk transfer)")
    data_rate_bps: float = param(0.0, unit="bit/s", ge=0, doc="data sensed per second while sensing (0: a fixed store)")
    sensing_start_s: float = param(0.0, unit="s", ge=0, doc="sensing begins at this bus time (or later, at start_after)")
    start_after: StartAfter | None = param(None, doc="sensing begins at this phase event (e.g. the rover placed)")
    sensing_s: float | None = param(None, unit="s", gt=0, doc="sensing lasts this long (none: to the end of the run)")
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
        if self.data_rate_bps == 0:
            for name in ("start_after", "sensing_s"):
                if getattr(self, name) is not None:
                    raise ParamError(name, "only a sensor that senses (data_rate_bps > 0) has a sensing phase")
            if self.data_bytes == 0:
                raise ParamError("data_bytes", "a sensor that does not sense (data_rate_bps = 0) needs data")
            if self.chunk_bytes > self.data_bytes:
                raise ParamError("chunk_bytes", f"exceeds data_bytes ({self.data_bytes})")


class SensorStore:
    """The sensor node's data, its sensing and its upload (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.tx, self.rx = tx_key(p.node), rx_key(p.node)
        self.state_key = state_key(p.node)
        self.sensing = p.data_rate_bps > 0
        self.handoff = HandOff(p.start_after)
        publishes = [self.tx, self.state_key] if p.body else [self.tx]
        if self.sensing:
            publishes.append(phase_key(context.name))
        self.publishes = tuple(publishes)
        self.subscribes = {self.rx: PayloadRx.decode, **self.handoff.subscribes}
        if p.placement == "sweep":
            self.position = draw_placement(context.seed, p.pad).sensor
        else:
            self.position = np.asarray(p.position, dtype=float)
        self.sensing_from_us: int | None = None
        self.sensing_done_us: int | None = None
        self.snapshot_bytes: int | None = None
        self.snapshot_us: int | None = None
        self.message_id = 0
        self.requests: list[tuple[float, int]] = []
        self.chunks_sent = 0
        self.bytes_sent = 0

    def held_bytes(self, t_us: int) -> int:
        """What the store holds at ``t_us``: data_bytes plus what was sensed by then, bytes."""
        if self.sensing_from_us is None or t_us <= self.sensing_from_us:
            return self.p.data_bytes
        sensed_us = t_us - self.sensing_from_us
        if self.p.sensing_s is not None:
            sensed_us = min(sensed_us, round(self.p.sensing_s * 1e6))
        return self.p.data_bytes + math.floor(self.p.data_rate_bps * sensed_us / 8e6)   # whole bytes sensed

    def _chunk_count(self, total: int) -> int:
        return -(-total // self.p.chunk_bytes)

    def _sense(self, info: StepInfo, inbox: Inbox) -> None:
        """Begin and end sensing; the phase events (module docstring)."""
        p = self.p
        if self.sensing_from_us is None:
            if self.handoff.failure:
                return
            if self.handoff.update(info.t_us, inbox) and info.t_us >= round(p.sensing_start_s * 1e6):
                self.sensing_from_us = info.t_us
                publish_phase(self.context, "sensor", "started", info.t_us, data_rate_bps=p.data_rate_bps)
            elif self.handoff.failure:
                publish_phase(self.context, "sensor", "failed", info.t_us, reason=self.handoff.failure)
        elif (self.sensing_done_us is None and p.sensing_s is not None
              and info.t_us >= self.sensing_from_us + round(p.sensing_s * 1e6)):
            self.sensing_done_us = info.t_us
            publish_phase(self.context, "sensor", "done", info.t_us, bytes_sensed=self.held_bytes(info.t_us))

    def _send_from(self, first: int) -> None:
        p, total = self.p, self.snapshot_bytes
        count = self._chunk_count(total)
        for index in range(min(first, count), count):
            size = min(p.chunk_bytes, total - index * p.chunk_bytes)
            header = CHUNK.pack(index, count, total)
            tx = PayloadTx(self.message_id, p.mule, Medium.OPTICAL, header, size_bytes=size)
            self.context.publish(self.tx, tx.encode())
            self.message_id += 1
            self.chunks_sent += 1
            self.bytes_sent += size

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        if self.p.body:
            body = BodyState(BodyKind.SENSOR, info.t_us + info.dt_us, self.position, on_ground=True)
            self.context.publish(self.state_key, body.encode())
        if self.sensing:
            self._sense(info, inbox)
        for rx in inbox.values(self.rx):
            first = decode_request(rx.payload)
            if first is None or rx.src != self.p.mule:
                continue
            self.requests.append((info.t_us / 1e6, first))
            if self.snapshot_bytes is None:
                held = self.held_bytes(info.t_us)
                if held == 0:
                    continue
                self.snapshot_bytes, self.snapshot_us = held, info.t_us
            self._send_from(first)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        held = self.held_bytes(info.t_us)
        total = held if self.snapshot_bytes is None else self.snapshot_bytes
        out = {
            "node": self.p.node,
            "position_m": [round(float(v), 6) for v in self.position] if self.p.body else None,
            "data_bytes": total,
            "chunks": self._chunk_count(total),
            "requests": [{"t_s": t, "first_chunk": c} for t, c in self.requests],
            "chunks_sent": self.chunks_sent,
            "bytes_handed_to_radio": self.bytes_sent,
        }
        if self.sensing:
            out["sensing"] = {
                "data_rate_bps": self.p.data_rate_bps,
                "started_s": None if self.sensing_from_us is None else self.sensing_from_us / 1e6,
                "ended_s": None if self.sensing_done_us is None else self.sensing_done_us / 1e6,
                "bytes_sensed": held - self.p.data_bytes,
                "snapshot_s": None if self.snapshot_us is None else self.snapshot_us / 1e6,
                "snapshot_bytes": self.snapshot_bytes,
                "bytes_left_on_sensor": held - (self.snapshot_bytes or 0),
            }
        return out


def create(context: ParticipantContext) -> SensorStore:
    return SensorStore(context)
