"""Payload traffic carried only over modelled links: a pure, deterministic engine.

A mission enqueues a payload from one node to another (or a one-hop broadcast to its
current neighbours) on ``"rf"`` or ``"optical"``. Each :meth:`TrafficEngine.step` moves
bytes over the links that exist at that step, at most ``rate * dt`` bytes per directed
link, first-in first-out, store-and-forward through relays along the path that
minimises sum(1 / rate) (the store-and-forward transfer time of a message). A message
finishes at most one hop per step, so it arrives at a later step than it was sent.
Queues are bounded per node and medium; what overflows, outlives ``ttl_steps`` or is lost
on an unreliable hop is dropped and counted.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

log = logging.getLogger(__name__)

BROADCAST = -1
MEDIA = ("rf", "optical")


@dataclass(frozen=True)
class Delivery:
    """A payload that reached its destination during a step.

    Attributes
    ----------
    message_id, src, dst : ids and node indices (``dst`` is the receiving node).
    nbytes : payload size, bytes.  payload : the object handed to :meth:`enqueue`.
    medium : ``"rf"`` or ``"optical"``.  hops : links traversed.
    sent_step, delivered_step : engine step counters.
    """

    message_id: int
    src: int
    dst: int
    nbytes: int
    payload: Any
    medium: str
    hops: int
    sent_step: int
    delivered_step: int


@dataclass
class _Message:
    message_id: int
    src: int
    dst: int
    nbytes: int
    payload: Any
    medium: str
    reliable: bool
    sent_step: int
    at: int
    hops: int = 0
    next_hop: int | None = None
    progress: float = 0.0
    waited: int = 0


@dataclass
class LinkCounters:
    """Bytes per directed link and medium: put on the link, received intact, dropped."""

    sent: float = 0.0
    delivered: float = 0.0
    dropped: float = 0.0


@dataclass
class TrafficEngine:
    """Store-and-forward traffic over the links of each step.

    Parameters
    ----------
    n_nodes : number of nodes (indices 0..N-1, the channel's radio order).
    queue_limit_bytes : bound of each node's queue per medium, bytes.
    ttl_steps : steps a message may wait without a route before it is dropped (None: forever).
    """

    n_nodes: int
    queue_limit_bytes: float = 64e6
    ttl_steps: int | None = None
    step_index: int = 0
    links: dict[tuple[str, int, int], LinkCounters] = field(default_factory=dict)
    dropped_at_node: dict[tuple[str, int], float] = field(default_factory=dict)
    _queues: dict[tuple[str, int], list[_Message]] = field(default_factory=dict)
    _next_id: int = 0

    def queued_bytes(self, medium: str, node: int) -> float:
        """Bytes waiting at ``node`` on ``medium`` (not yet through their current hop)."""
        return float(sum(m.nbytes - m.progress for m in self._queues.get((medium, node), [])))

    def enqueue(self, src: int, dst: int, nbytes: int, payload: Any = None,
                medium: str = "rf", reliable: bool = True) -> int | None:
        """Queue a payload at ``src`` for ``dst`` (or :data:`BROADCAST`); its id, None if dropped."""
        if medium not in MEDIA:
            raise ValueError(f"unknown medium {medium!r}; expected one of {MEDIA}")
        if not (0 <= src < self.n_nodes) or not (dst == BROADCAST or 0 <= dst < self.n_nodes):
            raise ValueError(f"bad endpoints {src} -> {dst} for {self.n_nodes} nodes")
        if dst == src or nbytes <= 0:
            raise ValueError("a payload needs another destination and a positive size")
        message_id, self._next_id = self._next_id, self._next_id + 1
        msg = _Message(message_id, src, dst, int(nbytes), payload, medium, reliable,
                       self.step_index, src)
        return message_id if self._admit(msg, src) else None

    def _admit(self, msg: _Message, node: int) -> bool:
        if self.queued_bytes(msg.medium, node) + msg.nbytes > self.queue_limit_bytes:
            key = (msg.medium, node)
            self.dropped_at_node[key] = self.dropped_at_node.get(key, 0.0) + msg.nbytes
            log.debug("queue full at node %d: dropped message %d", node, msg.message_id)
            return False
        msg.at, msg.next_hop, msg.progress, msg.waited = node, None, 0.0, 0
        self._queues.setdefault((msg.medium, node), []).append(msg)
        return True

    def _counter(self, medium: str, i: int, j: int) -> LinkCounters:
        return self.links.setdefault((medium, i, j), LinkCounters())

    def step(self, link_rates_bytes_per_s: dict[str, np.ndarray], dt: float,
             loss_probability: dict[str, np.ndarray] | None = None,
             rng: np.random.Generator | None = None) -> list[Delivery]:
        """Advance one step of ``dt`` s and return the payloads delivered in it.

        Parameters
        ----------
        link_rates_bytes_per_s : per medium, goodput of each directed link ``[tx, rx]``,
            bytes/s, shape (N, N); zero where there is no link.
        dt : step length, s.
        loss_probability : per medium, probability ``[tx, rx]`` that an unreliable
            message is lost on completing a hop (e.g. the packet error rate).
        rng : generator for those losses (required with ``loss_probability``).
        """
        self.step_index += 1
        deliveries: list[Delivery] = []
        arrivals: list[tuple[_Message, int]] = []
        for medium in MEDIA:
            busy = self._busy(medium)  # broadcasts expand within a node's queue: the same nodes after
            if not busy:
                continue  # nothing queued on this medium: no work, and no (N, N) capacity to build
            rates = np.asarray(link_rates_bytes_per_s.get(medium, np.zeros((self.n_nodes,) * 2)))
            capacity = rates * dt
            loss = None if loss_probability is None else loss_probability.get(medium)
            self._expand_broadcasts(medium, rates)
            next_hop = self._routes(medium, rates)
            for node in busy:
                queue = self._queues[(medium, node)]
                keep: list[_Message] = []
                for msg in queue:
                    done = self._advance(msg, rates, capacity, next_hop)
                    if done is None:
                        keep.append(msg)
                        continue
                    if self._lost(msg, loss, rng):
                        continue
                    if done == msg.dst:
                        deliveries.append(Delivery(msg.message_id, msg.src, msg.dst, msg.nbytes,
                                                   msg.payload, medium, msg.hops, msg.sent_step,
                                                   self.step_index))
                    else:
                        arrivals.append((msg, done))
                self._queues[(medium, node)] = self._expire(keep)
        for msg, node in arrivals:
            self._admit(msg, node)
        return deliveries

    def _busy(self, medium: str) -> list[int]:
        """Nodes with a message queued on ``medium``, in node order (an empty queue has no work)."""
        return sorted(node for (med, node), queue in self._queues.items() if med == medium and queue)

    def _expand_broadcasts(self, medium: str, rates: np.ndarray) -> None:
        for node in self._busy(medium):
            queue = self._queues[(medium, node)]
            out: list[_Message] = []
            for msg in queue:
                neighbours = np.flatnonzero(rates[node] > 0.0)
                if msg.dst != BROADCAST or neighbours.size == 0:
                    out.append(msg)
                    continue
                for j in neighbours:
                    out.append(_Message(msg.message_id, msg.src, int(j), msg.nbytes, msg.payload,
                                        medium, msg.reliable, msg.sent_step, node))
            self._queues[(medium, node)] = out

    def _routes(self, medium: str, rates: np.ndarray) -> dict[int, np.ndarray]:
        """Next hop toward each wanted destination: ``route[dst][node]`` (-9999: none)."""
        wanted = sorted({m.dst for (med, _), q in self._queues.items() if med == medium
                         for m in q if m.dst != BROADCAST})
        if not wanted:
            return {}
        with np.errstate(divide="ignore"):
            cost = np.where(rates > 0.0, 1.0 / rates, 0.0)
        np.fill_diagonal(cost, 0.0)
        # paths from dst over the reversed graph: predecessor of ``node`` = its next hop
        _, pred = dijkstra(csr_matrix(cost.T), directed=True, indices=wanted,
                           return_predecessors=True)
        return {dst: pred[row] for row, dst in enumerate(wanted)}

    def _advance(self, msg: _Message, rates: np.ndarray, capacity: np.ndarray,
                 route: dict[int, np.ndarray]) -> int | None:
        """Move bytes of ``msg`` over its next hop; the node reached when the hop completes."""
        if msg.dst == BROADCAST:
            msg.waited += 1
            return None
        if msg.next_hop is None or rates[msg.at, msg.next_hop] <= 0.0:
            hop = int(route[msg.dst][msg.at]) if msg.dst in route else -9999
            msg.next_hop, msg.progress = (hop, 0.0) if hop >= 0 else (None, 0.0)
        if msg.next_hop is None:
            msg.waited += 1
            return None
        msg.waited = 0
        i, j = msg.at, msg.next_hop
        moved = min(msg.nbytes - msg.progress, capacity[i, j])
        capacity[i, j] -= moved
        msg.progress += moved
        counter = self._counter(msg.medium, i, j)
        counter.sent += moved
        if msg.progress < msg.nbytes - 1e-9:
            return None
        counter.delivered += msg.nbytes
        msg.hops += 1
        return j

    def _lost(self, msg: _Message, loss: np.ndarray | None, rng: np.random.Generator | None) -> bool:
        if msg.reliable or loss is None:
            return False
        if rng is None:
            raise ValueError("loss_probability needs an rng")
        i, j = msg.at, msg.next_hop
        if rng.random() < loss[i, j]:
            counter = self._counter(msg.medium, i, j)
            counter.delivered -= msg.nbytes
            counter.dropped += msg.nbytes
            return True
        return False

    def _expire(self, queue: list[_Message]) -> list[_Message]:
        if self.ttl_steps is None:
            return queue
        kept = []
        for msg in queue:
            if msg.waited > self.ttl_steps:
                key = (msg.medium, msg.at)
                self.dropped_at_node[key] = self.dropped_at_node.get(key, 0.0) + msg.nbytes
            else:
                kept.append(msg)
        return kept

    def summary(self) -> dict[str, Any]:
        """JSON-ready per-link and per-node byte counters for ``summary.json``."""
        links = [{"medium": m, "src": i, "dst": j, "bytes_sent": c.sent,
                  "bytes_delivered": c.delivered, "bytes_dropped": c.dropped}
                 for (m, i, j), c in sorted(self.links.items())]
        nodes = [{"medium": m, "node": n, "bytes_dropped": b}
                 for (m, n), b in sorted(self.dropped_at_node.items())]
        return {"links": links, "node_drops": nodes}
