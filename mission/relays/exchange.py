"""The Q-function exchange between neighbouring relays, over the modelled radio.

After each learning step a relay sends its individual table Q-bar_j (3.30) to every relay
neighbour in B_rj as one payload (``net/tx/<relay>`` -> ``net/rx/<neighbour>``), so a
link that is down at that moment loses the update. The receiver keeps, per neighbour,
the newest table that arrived since its own last learning step and hands those to (3.31).

Payload (little-endian): magic ``b"QX"``, version u8, learning step t u32, then the
4 x 5 table as float64, row-major (168 bytes).

Loss accounting: the relays learn on one shared grid (every relay's t-th update happens
at the same simulated time), so a receiver knows that each neighbour sent table t when it
sent its own table t. A table counts as lost when it has not arrived ``settle_steps`` bus
steps after it was sent (longer than the channel's time-to-live for an unrouted payload).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mission.relays.antenna_state import N_ANTENNAS
from mission.relays.qlearning import N_ACTIONS

MAGIC = b"QX"
VERSION = 1
_HEADER = struct.Struct("<2sBI")
_TABLE = N_ANTENNAS * N_ACTIONS
PAYLOAD_BYTES = _HEADER.size + 8 * _TABLE


def encode_table(t: int, q_bar: NDArray[np.float64]) -> bytes:
    """Payload of one exchange message (module docstring)."""
    return _HEADER.pack(MAGIC, VERSION, t) + np.ascontiguousarray(q_bar, "<f8").reshape(_TABLE).tobytes()


def decode_table(payload: bytes) -> tuple[int, NDArray[np.float64]]:
    """(t, Q-bar) of a payload; ValueError for anything else."""
    if len(payload) != PAYLOAD_BYTES:
        raise ValueError(f"Q exchange payload of {len(payload)} bytes, expected {PAYLOAD_BYTES}")
    magic, version, t = _HEADER.unpack_from(payload)
    if magic != MAGIC or version != VERSION:
        raise ValueError(f"not a Q exchange payload (magic {magic!r}, version {version})")
    table = np.frombuffer(payload, "<f8", _TABLE, _HEADER.size).reshape(N_ANTENNAS, N_ACTIONS).copy()
    return t, table


@dataclass
class ExchangeLedger:
    """Tables received from the relay neighbours, and what was sent, delivered and lost."""

    neighbours: tuple[str, ...]
    settle_steps: int
    sent: int = 0
    delivered: int = 0
    rejected: int = 0
    _inbox: dict[str, tuple[int, NDArray[np.float64]]] = field(default_factory=dict)
    _sent_at: list[int] = field(default_factory=list)  # bus step of own table t, by t
    _arrived: dict[str, set[int]] = field(default_factory=dict)

    def record_sent(self, step: int, copies: int) -> None:
        """Own table t = len(sent_at) went out at bus ``step`` to ``copies`` neighbours."""
        self._sent_at.append(step)
        self.sent += copies

    def receive(self, src: str, payload: bytes) -> None:
        """A table from ``src`` arrived."""
        try:
            t, table = decode_table(payload)
        except ValueError:
            self.rejected += 1
            return
        if src not in self.neighbours:
            self.rejected += 1
            return
        self.delivered += 1
        self._arrived.setdefault(src, set()).add(t)
        newest = self._inbox.get(src)
        if newest is None or t >= newest[0]:
            self._inbox[src] = (t, table)

    def take(self) -> list[NDArray[np.float64]]:
        """The newest table of each neighbour that arrived since the last take, in name order."""
        tables = [self._inbox[n][1] for n in sorted(self._inbox)]
        self._inbox.clear()
        return tables

    def lost(self, now_step: int) -> int:
        """Tables the neighbours sent this relay that have not arrived ``settle_steps`` later."""
        settled = [t for t, step in enumerate(self._sent_at) if now_step - step >= self.settle_steps]
        return sum(1 for n in self.neighbours for t in settled if t not in self._arrived.get(n, ()))

    def settled(self, now_step: int) -> int:
        """Tables addressed to this relay whose fate is known (arrived or lost)."""
        count = sum(1 for step in self._sent_at if now_step - step >= self.settle_steps)
        return count * len(self.neighbours)


def exchange_pairs(neighbour_sets: dict[str, Iterable[str]]) -> list[tuple[str, str]]:
    """Directed relay-to-relay pairs (j, i) with i in B_rj, in name order."""
    return sorted((j, i) for j, members in neighbour_sets.items() for i in members)
