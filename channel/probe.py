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

Every key is declared in :class:`Params`, :class:`Flow` and :class:`Bulk` (with
``reliable = false`` a payload is lost with the link's packet error rate instead of
retransmitted); node names must be bodies of the scenario. Broadcast (``dst = "*"``) is
the channel's, not the probe's: a probe always names its destination.

Outputs: ``<name>_rx.csv`` (one row per payload received, with the channel's stamps and
whether its content arrived intact), ``<name>_rss.csv`` (per step, the RSS of each
watched neighbour as reported on ``net/rss/<node>``), and a summary.
"""

from __future__ import annotations

import hashlib
import logging
import math
import struct
from dataclasses import dataclass

from bridge.inbox import Inbox
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas import net
from bridge.timeseries import TimeSeriesWriter
from channel.records import RssRecord, RxRecord

log = logging.getLogger(__name__)

_STAMP = struct.Struct("<QQ")  # message id, publication step time
_MEDIA = {"rf": net.Medium.RF, "optical": net.Medium.OPTICAL}


def content(message_id: int, t_us: int, size: int) -> bytes:
    """Deterministic payload of ``size`` bytes (>= 16) that identifies itself."""
    head = _STAMP.pack(message_id, t_us)
    seed = hashlib.sha256(head).digest()
    body = (seed * (size // len(seed) + 1))[: max(size - len(head), 0)]
    return head + body


@dataclass(frozen=True)
class Flow:
    """``flows[i]``: a payload of ``size_bytes`` every ``every_steps`` steps in [start_s, stop_s)."""

    dst: str = param(ref="body", doc="destination radio node")
    medium: str = param("rf", choices=tuple(_MEDIA), doc="physical layer")
    size_bytes: int = param(100, unit="B", ge=_STAMP.size, doc="payload size (its 16-byte stamp included)")
    every_steps: int = param(1, ge=1, doc="send at every n-th bus step")
    start_s: float = param(0.0, unit="s", ge=0, doc="first send at or after")
    stop_s: float = param(math.inf, unit="s", ge=0, allow_inf=True, doc="no send at or after")
    reliable: bool = param(True, doc="false: lost with the link's packet error rate")

    def __post_init__(self) -> None:
        if self.stop_s < self.start_s:
            raise ParamError("stop_s", f"{self.stop_s:g} is before start_s ({self.start_s:g})")


@dataclass(frozen=True)
class Bulk:
    """``bulk[i]``: one payload of ``size_bytes`` at ``at_s``."""

    dst: str = param(ref="body", doc="destination radio node")
    medium: str = param("rf", choices=tuple(_MEDIA), doc="physical layer")
    size_bytes: int = param(100, unit="B", ge=_STAMP.size, doc="payload size on the link")
    at_s: float = param(0.0, unit="s", ge=0, doc="sent at the first step at or after")
    carried: bool = param(True, doc="real bytes through the bus (false: a 16-byte stand-in)")
    reliable: bool = param(True, doc="false: lost with the link's packet error rate")


@dataclass(frozen=True)
class Params:
    """``[participants.params]`` of a probe (see the module docstring)."""

    node: str = param(ref="body", doc="the radio node it speaks for")
    flows: tuple[Flow, ...] = param((), doc="periodic payloads")
    bulk: tuple[Bulk, ...] = param((), doc="one-off payloads")
    watch: tuple[str, ...] = param((), ref="body", doc="neighbours whose RSS is logged")
    plots: bool = param(True, doc="write <name>_link.png (RSS, goodput, delay) at the end")

    def __post_init__(self) -> None:
        for key, specs in (("flows", self.flows), ("bulk", self.bulk)):
            for i, spec in enumerate(specs):
                if spec.dst == self.node:
                    raise ParamError(f"{key}[{i}].dst", f"{spec.dst!r} is this probe's own node")


class Probe:
    """Traffic probe participant (see the module docstring)."""

    publishes = (net.tx_key.any,)

    def __init__(self, context: ParticipantContext) -> None:
        params: Params = context.params
        self.context = context
        self.node = params.node
        self.flows = params.flows
        self.bulk = params.bulk
        self.bulk_sent = [False] * len(self.bulk)
        self.watch = params.watch
        self.plots = params.plots
        self.subscribes = {net.rx_key(self.node): net.PayloadRx.decode}
        if self.watch:  # without neighbours to log, the RSS table is not worth decoding
            self.subscribes[net.rss_key(self.node)] = net.RssReport.decode
        self.next_id = 0
        self.sent = 0
        self.received = 0
        self.intact = 0
        self.hops: dict[str, int] = {}
        self.rx_csv = TimeSeriesWriter(context.out_dir / f"{context.name}_rx.csv", RxRecord)
        self.rss_csv = TimeSeriesWriter(context.out_dir / f"{context.name}_rss.csv", RssRecord)

    def _send(self, t_us: int, spec: Flow | Bulk, carried: bool = True) -> None:
        message_id, self.next_id = self.next_id, self.next_id + 1
        payload = (content(message_id, t_us, spec.size_bytes) if carried
                   else _STAMP.pack(message_id, t_us))
        tx = net.PayloadTx(message_id, spec.dst, _MEDIA[spec.medium], payload,
                           0 if carried else spec.size_bytes, spec.reliable)
        self.context.publish(net.tx_key(self.node), tx.encode())
        self.sent += 1

    def _read(self, info: StepInfo, inbox: Inbox) -> None:
        for rx in inbox.values(net.rx_key(self.node)):
            mid, t_pub = _STAMP.unpack_from(rx.payload)
            ok = (rx.payload == content(mid, t_pub, rx.size_bytes)
                  if len(rx.payload) == rx.size_bytes else len(rx.payload) == _STAMP.size)
            self.received += 1
            self.intact += ok
            self.hops[str(rx.hops)] = self.hops.get(str(rx.hops), 0) + 1
            self.rx_csv.write_record(RxRecord(info.t_us / 1e6, rx.message_id, rx.src, rx.medium.name.lower(),
                                              rx.hops, rx.size_bytes, rx.sent_t_us / 1e6,
                                              rx.delivered_t_us / 1e6, ok))
        for report in inbox.values(net.rss_key(self.node)):
            for nb in self.watch:
                if nb in report.neighbours:
                    k = report.neighbours.index(nb)
                    self.rss_csv.write_record(RssRecord(info.t_us / 1e6, report.t_us / 1e6, nb,
                                                        round(float(report.pair_rss[k]), 4),
                                                        bool(report.connected[k])))

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self._read(info, inbox)
        t_s = info.t_s
        for flow in self.flows:
            if flow.start_s <= t_s < flow.stop_s and info.step % flow.every_steps == 0:
                self._send(info.t_us, flow)
        for i, bulk in enumerate(self.bulk):
            if not self.bulk_sent[i] and t_s >= bulk.at_s:
                self.bulk_sent[i] = True
                self._send(info.t_us, bulk, bulk.carried)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        self._read(info, inbox)
        summary = {"node": self.node, "sent": self.sent, "received": self.received,
                   "intact": self.intact, "hops": dict(sorted(self.hops.items()))}
        if self.plots:
            self.close()
            try:
                from channel.probe_plots import write_link_plot  # matplotlib only when plotting
                path = write_link_plot(self.context.out_dir, self.context.name, info.t_s, self.context.plot_format)
                if path is not None:
                    summary["plots"] = [path.name]
            except Exception:  # a plotting failure must not lose the summary
                log.exception("probe plot failed")
        return summary

    def close(self) -> None:
        self.rx_csv.close()
        self.rss_csv.close()


def create(context: ParticipantContext) -> Probe:
    return Probe(context)
