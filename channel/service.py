"""The channel service: a lockstep participant standing for every radio of the run.

Each step it takes the bodies' ground truth (``state/<node>``), evaluates every RF and
optical link at once (:mod:`channel.links`), and publishes what the radios would measure:

- ``net/rss/<node>``: the node's whole neighbour table, per antenna, after selection
  diversity (3.21)/(3.28), aggregate (3.19), per neighbour (3.20), C_ij (3.22);
- ``net/optical/<tx>/<rx>``: power, (4.37) strength, SNR, (4.9) bit rate, in-cone flag,
  for every ordered pair of optical transceivers;
- ``net/graph``: C (3.22), rank of L (3.23), index (3.24), components.

It also carries mission payloads: ``net/tx/<node>`` in, ``net/rx/<dst>`` out, only over
the links of the step, at most rate x dt bytes per link and step, store-and-forward
through relays (:class:`channel.traffic.TrafficEngine`). Per-link byte counters go to
``summary.json``; ``<name>_graph.csv`` holds the connectivity index over time.

Parameters are declared in :class:`channel.service_config.Params` (the SDK parses and
checks them before step 0); the inbox is routed by pattern to the schema decoders, a
malformed message is logged and, if it is a payload, counted as rejected.

Timing: a body publishes at step k its state at t_{k+1}; the service computes at step
k+1 (whose start time is t_{k+1}) and stamps its measurements t_{k+1}; missions read them
at step k+2. A payload published in step k is taken at t_{k+1} and is delivered at the
end of the step in which its last byte crosses its last hop.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from bridge.inbox import Inbox, Received
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas import net
from bridge.geometry import rotation_from_quaternion
from bridge.schemas.clock import SchemaError
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyKind, BodyState
from bridge.timeseries import TimeSeriesWriter
from channel.records import GraphRecord
from channel.cutoff import cutoff_is_on
from channel.links import Poses, link_rates, optical_axes, optical_step, rf_step, shadowing_rho
from channel.service_config import Params, ServiceConfig
from channel.traffic import BROADCAST, TrafficEngine

__all__ = ["ChannelService", "Params", "create"]  # Params: what the SDK parses the params into

log = logging.getLogger(__name__)

_MEDIUM_NAME = {net.Medium.RF: "rf", net.Medium.OPTICAL: "optical"}
_MEDIUM = {"rf": net.Medium.RF, "optical": net.Medium.OPTICAL}


def _tolerant(decode: Callable[[bytes], Any]) -> Callable[[bytes], Any]:
    """``decode``, but a malformed payload gives its SchemaError instead of raising.

    Missions' payloads come from code the channel does not trust to be right: a bad one
    is counted and logged, not a reason to end the run.
    """
    def decode_or_error(payload: bytes) -> Any:
        try:
            return decode(payload)
        except SchemaError as exc:
            return exc
    return decode_or_error


def _node(key: str, chunk: int) -> str:
    """Chunk ``chunk`` of ``key``: the node of ``state/<node>``, ``net/tx/<node>``, ..."""
    return key.split("/")[chunk]


class ChannelService:
    """Lockstep participant of the channel (see the module docstring)."""

    publishes = (net.rss_key.any, net.optical_key.any, net.GRAPH_KEY, net.rx_key.any)
    subscribes = {
        state_key.any: _tolerant(BodyState.decode),
        net.tx_key.any: _tolerant(net.PayloadTx.decode),
        net.gimbal_key.any: _tolerant(net.GimbalReport.decode),
    }

    def __init__(self, context: ParticipantContext) -> None:
        self.context = context
        self.config = ServiceConfig.from_params(context.params)
        n = len(self.config.nodes)
        self.shadow_rng = context.rng("shadowing")
        self.traffic_rng = context.rng("traffic")
        self.optical_rng = context.rng("optical")  # zeta of (4.37); drawn only with a sigma
        self.positions = np.zeros((n, 3))
        self.quats = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.kinds = ["omni"] * n
        self.aerial = np.zeros(n, bool)
        self.active = np.zeros(n, bool)
        self.chi: np.ndarray | None = None
        self.chi_active: np.ndarray | None = None
        self.last_positions: np.ndarray | None = None
        oc = self.config.optical
        self.optical_nodes = np.array([self.config.index[m] for m in (oc.modes if oc else {})], int)
        self.optical_modes = list(oc.modes.values()) if oc else []
        m = len(self.optical_nodes)
        self.gimbal = np.tile([0.0, np.pi / 2], (m, 1))  # looking straight down until told
        self.gimbal_body = np.zeros(m, bool)
        self.engine = TrafficEngine(n, self.config.queue_limit_bytes, self.config.ttl_steps)
        self.counts = {"accepted": 0, "rejected": 0, "queue_full": 0, "delivered": 0,
                       "delivered_bytes": 0}
        self.index_sum, self.index_min, self.steps = 0.0, 1.0, 0
        self.csv = TimeSeriesWriter(context.out_dir / f"{context.name}_graph.csv", GraphRecord)

    # -- inputs ---------------------------------------------------------------------

    def _take(self, inbox: Inbox) -> list[tuple[str, net.PayloadTx]]:
        for item in self._decoded(inbox, state_key.any):
            self._place(_node(item.key, 1), item.value)
        for item in self._decoded(inbox, net.gimbal_key.any):
            self._point(_node(item.key, 1), item.value)
        return [(_node(item.key, 2), item.value) for item in self._decoded(inbox, net.tx_key.any)]

    def _decoded(self, inbox: Inbox, pattern: str) -> list[Received]:
        """The messages of ``pattern`` that decoded; the others logged (and counted if payloads)."""
        good = []
        for item in inbox.get(pattern):
            if isinstance(item.value, SchemaError):
                self.counts["rejected"] += pattern == net.tx_key.any
                log.warning("ignoring %s from %s: %s", item.key, item.sender, item.value)
            else:
                good.append(item)
        return good

    def _place(self, name: str, state: BodyState) -> None:
        i = self.config.index.get(name)
        if i is None:
            return
        self.positions[i] = state.position
        self.quats[i] = state.attitude_q
        quad = state.kind == BodyKind.QUADROTOR
        self.aerial[i] = quad
        self.kinds[i] = "quad4" if quad and name not in self.config.omni else "omni"
        self.active[i] = True

    def _point(self, name: str, report: net.GimbalReport) -> None:
        i = self.config.index.get(name)
        hits = np.flatnonzero(self.optical_nodes == i) if i is not None else []
        for row in hits:
            self.gimbal[row] = (report.pan_rad, report.tilt_rad)
            self.gimbal_body[row] = report.frame == net.GimbalFrame.BODY

    def _enqueue(self, t_us: int, src_name: str, tx: net.PayloadTx) -> None:
        index = self.config.index
        src = index.get(src_name)
        dst = BROADCAST if tx.dst == net.BROADCAST else index.get(tx.dst)
        if src is None or dst is None or dst == src:
            self.counts["rejected"] += 1
            log.warning("rejected payload %d: %s -> %s is not a pair of radio nodes",
                        tx.message_id, src_name, tx.dst)
            return
        item = (tx.message_id, src_name, tx.payload, tx.link_bytes, t_us)
        got = self.engine.enqueue(src, dst, tx.link_bytes, item, _MEDIUM_NAME[tx.medium], tx.reliable)
        self.counts["accepted" if got is not None else "queue_full"] += 1

    # -- step -----------------------------------------------------------------------

    def _poses(self) -> Poses:
        return Poses(self.positions.copy(), rotation_from_quaternion(self.quats), tuple(self.kinds),
                     self.aerial.copy(), self.active.copy())

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        sends = self._take(inbox)
        poses = self._poses()
        if self.chi_active is None or not np.array_equal(self.chi_active, poses.active):
            self.chi, self.last_positions = None, None  # a node joined: fresh shadowing
        moved = (np.zeros(len(poses.kinds)) if self.last_positions is None
                 else np.linalg.norm(poses.positions - self.last_positions, axis=1))
        rho = shadowing_rho(self.config, info.dt_s, moved[poses.active])
        rf, self.chi = rf_step(poses, self.config, self.shadow_rng, self.chi, rho)
        self.chi_active, self.last_positions = poses.active, poses.positions
        self._publish_rf(info.t_us, rf, poses)
        optical = None
        if len(self.optical_nodes):
            axes = optical_axes(poses, self.optical_nodes, self.optical_modes, self.gimbal,
                                self.gimbal_body)
            optical = optical_step(poses, self.config, self.optical_nodes, axes, self.optical_rng)
            self._publish_optical(info.t_us, optical, poses)
        for src_name, tx in sends:
            self._enqueue(info.t_us, src_name, tx)
        rates, loss = link_rates(self.config, rf.graph, optical)
        for d in self.engine.step(rates, info.dt_s, loss, self.traffic_rng):
            message_id, src_name, payload, size, sent_t_us = d.payload
            rx = net.PayloadRx(message_id, src_name, self.config.nodes[d.dst], _MEDIUM[d.medium],
                               d.hops, size, sent_t_us, info.t_us + info.dt_us, payload)
            self.context.publish(net.rx_key(rx.dst), rx.encode())
            self.counts["delivered"] += 1
            self.counts["delivered_bytes"] += size

    def _publish_rf(self, t_us: int, rf, poses: Poses) -> None:
        g = rf.graph
        nodes = self.config.nodes
        active = np.flatnonzero(poses.active)
        if active.size:
            antennas = np.array([4 if k == "quad4" else 1 for k in poses.kinds])
            # with the cutoff a node reports the neighbours within its reach (decision 22):
            # the evaluated pairs, the only ones with a finite RSS
            heard = np.isfinite(rf.pair_rss) if cutoff_is_on(self.config.rf) else None
            payloads = net.encode_rss_batch(t_us, nodes, active, antennas, rf.rss_per_antenna,
                                            rf.pair_rss, rf.best_antenna, g.matrix,
                                            rf.aggregate_per_antenna, rf.aggregate, heard)
            for i, payload in zip(active, payloads):
                self.context.publish(net.rss_key(nodes[i]), payload)
        report = net.GraphReport(t_us, nodes, g.matrix, g.rank, g.index,
                                 g.labels.astype(np.uint16), g.n_components)
        self.context.publish(net.GRAPH_KEY, report.encode())
        if poses.active.all():  # a measured graph: every node's pose known, every pair measured
            self.steps += 1
            self.index_sum += g.index
            self.index_min = min(self.index_min, g.index)
        self.csv.write_record(GraphRecord(t_us / 1e6, round(float(g.index), 6), g.rank, g.n_components,
                                          int(g.matrix.sum()) // 2))

    def _publish_optical(self, t_us: int, o, poses: Poses) -> None:
        nodes = self.config.nodes
        for a, i in enumerate(o.nodes):
            for b, j in enumerate(o.nodes):
                if a == b or not (poses.active[i] and poses.active[j]):
                    continue
                report = net.OpticalReport(
                    t_us, nodes[i], nodes[j], float(o.distance[a, b]), float(o.phi[a, b]),
                    float(o.psi[a, b]), float(o.power_w[a, b]), float(o.strength_db[a, b]),
                    float(o.snr_db[a, b]), float(o.bit_rate[a, b]), bool(o.in_cone[a, b]),
                    bool(o.link[a, b]))
                self.context.publish(net.optical_key(nodes[i], nodes[j]), report.encode())

    # -- end ------------------------------------------------------------------------

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        nodes = self.config.nodes
        traffic = self.engine.summary()
        for row in traffic["links"]:
            row["src"], row["dst"] = nodes[row["src"]], nodes[row["dst"]]
        for row in traffic["node_drops"]:
            row["node"] = nodes[row["node"]]
        return {
            "nodes": list(nodes),
            "payloads": dict(self.counts),
            "links": traffic["links"],
            "node_drops": traffic["node_drops"],
            "connectivity": {"steps": self.steps,  # of a measured graph; None without one
                             "min_index": self.index_min if self.steps else None,
                             "mean_index": self.index_sum / self.steps if self.steps else None},
        }

    def close(self) -> None:
        self.csv.close()


def create(context: ParticipantContext) -> ChannelService:
    return ChannelService(context)
