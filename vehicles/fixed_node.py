"""Fixed nodes: base station b (Sec. 3.1.1) and static sensor node (Sec. 4.3): position only."""

from __future__ import annotations

import dataclasses
import enum

import numpy as np


class NodeKind(enum.Enum):
    """Role of a fixed node."""

    BASE_STATION = "base_station"
    SENSOR = "sensor"


@dataclasses.dataclass(frozen=True, eq=False)
class FixedNodeState:
    """Batched fixed nodes.

    Attributes
    ----------
    position : numpy.ndarray
        Antenna / optical transceiver position, m, ENU, shape (N, 3).
    """

    position: np.ndarray


def initial_fixed_state(positions: np.ndarray) -> FixedNodeState:
    """Fixed nodes at ``positions`` (N, 3), m ENU."""
    return FixedNodeState(np.array(positions, dtype=float).reshape(-1, 3))


def step(state: FixedNodeState, command: object = None, dt_s: float = 0.0,
         rng: np.random.Generator | None = None) -> FixedNodeState:
    """Trivial dynamics: the node does not move, whatever the command."""
    del command, dt_s, rng
    return state


@dataclasses.dataclass(frozen=True)
class FixedNodeModel:
    """VehicleModel of a fixed node of the given kind."""

    kind: NodeKind = NodeKind.BASE_STATION

    def step(self, state: FixedNodeState, command: object = None, dt_s: float = 0.0,
             rng: np.random.Generator | None = None) -> FixedNodeState:
        """Return the state unchanged."""
        return step(state, command, dt_s, rng)
