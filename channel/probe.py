"""A traffic probe: the mission side of one radio node, like ``iperf`` for the channel.

It sends scripted payloads through the channel service and records what its radio hears,
exactly as a mission would (``net/tx/<node>`` out; ``net/rx/<node>`` and
``net/rss/<node>`` in). Scenario entry::

    [[participants]]
    name = "a_probe"
    module = "channel.probe"
    [participants.params]
    node = "a"                                   # the radio node it speaks for
    flows = [{ dst = "b", medium = "rf", size_bytes = 100, every_steps = 1,
               start_s = 0.0, stop_s = 10.0 }]
    bulk = [{ dst = "b", medium = "optical", size_bytes = 10_000_000, at_s = 1.0,
              carried = true }]                  # carried: real bytes through the bus
    watch = ["b"]                                # neighbours whose RSS is logged

Outputs: ``<name>_rx.csv`` (one row per payload received, with the channel's stamps and
whether its content arrived intact), ``<name>_rss.csv`` (per step, the RSS of each
watched neighbour as reported on ``net/rss/<node>``), and a summary.
"""

from __future__ import annotations

import hashlib
import math
import struct
from collections.abc import Sequence

from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas import net
from bridge.schemas.clock import Message

_STAMP = struct.Struct("<QQ")  # message id, publication step time
_MEDIA = {"rf": net.Medium.RF, "optical": net.Medium.OPTICAL}


def content(message_id: int, t_us: int, size: int) -> bytes:
    """Deterministic payload of ``size`` bytes (>= 16) that identifies itself."""
    head = _STAMP.pack(message_id, t_us)
    seed = hashlib.sha256(head).digest()
    body = (seed * (size // len(seed) + 1))[: max(size - len(head), 0)]
    return head + body


class Probe:
    """Traffic probe participant (see the module docstring)."""

    publishes = ("net/tx/*",)
    subscribes = ("net/rx/*", "net/rss/*")

    def __init__(self, context: ParticipantContext) -> None:
        params = context.params
        self.context = context
        self.node = str(params["node"])
        self.flows = [dict(f) for f in params.get("flows", [])]
        self.bulk = [dict(b) for b in params.get("bulk", [])]
        self.watch = tuple(params.get("watch", ()))
        for flow in self.flows + self.bulk:
            if flow.get("medium", "rf") not in _MEDIA:
                raise ValueError(f"probe {context.name!r}: medium must be rf or optical")
        self.next_id = 0
        self.sent = 0
        self.received = 0
        self.intact = 0
        self.hops: dict[str, int] = {}
        self.rx_csv = (context.out_dir / f"{context.name}_rx.csv").open("w", encoding="utf-8")
        self.rx_csv.write("step_t_us,message_id,src,medium,hops,size_bytes,sent_t_us,"
                          "delivered_t_us,intact\n")
        self.rss_csv = (context.out_dir / f"{context.name}_rss.csv").open("w", encoding="utf-8")
        self.rss_csv.write("step_t_us,measured_t_us,neighbour,pair_rss_db,connected\n")

    def _send(self, t_us: int, spec: dict, carried: bool = True) -> None:
        size = int(spec.get("size_bytes", 100))
        message_id, self.next_id = self.next_id, self.next_id + 1
        payload = content(message_id, t_us, size) if carried else _STAMP.pack(message_id, t_us)
        tx = net.PayloadTx(message_id, str(spec["dst"]), _MEDIA[spec.get("medium", "rf")],
                           payload, 0 if carried else size, bool(spec.get("reliable", True)))
        self.context.publish(net.tx_key(self.node), tx.encode())
        self.sent += 1

    def _read(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        for msg in inbox:
            if msg.key == net.rx_key(self.node):
                rx = net.PayloadRx.decode(msg.payload)
                mid, t_pub = _STAMP.unpack_from(rx.payload)
                ok = (rx.payload == content(mid, t_pub, rx.size_bytes)
                      if len(rx.payload) == rx.size_bytes else len(rx.payload) == _STAMP.size)
                self.received += 1
                self.intact += ok
                self.hops[str(rx.hops)] = self.hops.get(str(rx.hops), 0) + 1
                self.rx_csv.write(f"{info.t_us},{rx.message_id},{rx.src},{rx.medium.name.lower()},"
                                  f"{rx.hops},{rx.size_bytes},{rx.sent_t_us},{rx.delivered_t_us},"
                                  f"{int(ok)}\n")
            elif msg.key == net.rss_key(self.node) and self.watch:
                report = net.RssReport.decode(msg.payload)
                for nb in self.watch:
                    if nb in report.neighbours:
                        k = report.neighbours.index(nb)
                        self.rss_csv.write(f"{info.t_us},{report.t_us},{nb},"
                                           f"{report.pair_rss[k]:.4f},{int(report.connected[k])}\n")

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        self._read(info, inbox)
        t_s = info.t_s
        for flow in self.flows:
            every = int(flow.get("every_steps", 1))
            start, stop = float(flow.get("start_s", 0.0)), float(flow.get("stop_s", math.inf))
            if start <= t_s < stop and info.step % every == 0:
                self._send(info.t_us, flow)
        for bulk in self.bulk:
            if not bulk.get("_done") and t_s >= float(bulk.get("at_s", 0.0)):
                bulk["_done"] = True
                self._send(info.t_us, bulk, bool(bulk.get("carried", True)))

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        self._read(info, inbox)
        return {"node": self.node, "sent": self.sent, "received": self.received,
                "intact": self.intact, "hops": dict(sorted(self.hops.items()))}

    def close(self) -> None:
        self.rx_csv.close()
        self.rss_csv.close()


def create(context: ParticipantContext) -> Probe:
    return Probe(context)
