"""The base station's receiver of the data mule's deliveries: counts the bytes that reach it.

Subscribes to ``net/rx/<node>`` (what the channel service delivered to the base's radio),
takes the delivery chunks of :mod:`mission.datamule.delivery`, counts each chunk once per
sender, and answers each chunk it receives with an RF acknowledgement to its sender
(``net/tx/<node>``), so the mule knows when it may land. Its summary gives, per sender and
in all, the bytes delivered and ``t_delivered_s``: the bus time at which the last chunk of
a sender's announced total arrived (None while incomplete). The base's body (its
``state/<node>``) is :mod:`vehicles.fixed_participant`'s, as in the relays scenarios.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import rx_key, tx_key
from bridge.schemas.net import Medium, PayloadRx, PayloadTx
from mission.datamule.delivery import decode_chunk, encode_ack


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the base station's receiver."""

    node: str = param("base", ref="body", doc="the base station's radio node")


@dataclass
class _Source:
    """What one sender delivered."""

    count: int
    total: int
    chunks: dict[int, int] = field(default_factory=dict)   # index -> bytes
    first_us: int | None = None
    delivered_us: int | None = None

    @property
    def bytes(self) -> int:
        return sum(self.chunks.values())


class BaseStation:
    """The base's receiver (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        self.rx, self.tx = rx_key(p.node), tx_key(p.node)
        self.publishes = (self.tx,)
        self.subscribes = {self.rx: PayloadRx.decode}
        self.sources: dict[str, _Source] = {}
        self.message_id = 0
        self.duplicates = 0

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        for rx in inbox.values(self.rx):
            header = decode_chunk(rx.payload) if rx.medium == Medium.RF else None
            if header is None:
                continue
            index, count, total = header
            source = self.sources.setdefault(rx.src, _Source(count, total))
            if index in source.chunks:
                self.duplicates += 1
            else:
                source.chunks[index] = rx.size_bytes
                if source.first_us is None:
                    source.first_us = rx.delivered_t_us
                if len(source.chunks) == source.count:
                    source.delivered_us = rx.delivered_t_us
            ack = PayloadTx(self.message_id, rx.src, Medium.RF, encode_ack(index))
            self.context.publish(self.tx, ack.encode())
            self.message_id += 1

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        per = {name: {"bytes_delivered": s.bytes, "bytes_announced": s.total, "chunks": len(s.chunks),
                      "chunks_announced": s.count, "first_chunk_s": None if s.first_us is None else s.first_us / 1e6,
                      "t_delivered_s": None if s.delivered_us is None else s.delivered_us / 1e6,
                      "complete": s.delivered_us is not None}
               for name, s in sorted(self.sources.items())}
        done = [s.delivered_us for s in self.sources.values()]
        return {
            "node": self.context.params.node,
            "bytes_delivered": sum(s.bytes for s in self.sources.values()),
            "t_delivered_s": (max(done) / 1e6 if done and all(t is not None for t in done) else None),
            "duplicate_chunks": self.duplicates,
            "sources": per,
        }


def create(context: ParticipantContext) -> BaseStation:
    return BaseStation(context)
