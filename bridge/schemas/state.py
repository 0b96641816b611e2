"""``state/<name>``: ground-truth state of one body (the "mocap" stream), version 1.

Published by every vehicle and fixed node after each bus step, stamped with the simulated
time it holds for. World frame ENU (z up), body frame FLU; MAVLink's NED lives only in
:mod:`bridge.geometry.frames`. The channel service reads it to place radios; missions read
it as the dissertation's motion-capture system (100 Hz at the default 10 ms bus step). For
the rotation matrix use ``bridge.geometry.rotation_from_quaternion(state.attitude_q)``.

Fixed binary layout (little endian), 197 bytes, declared by the fields of :class:`BodyState`
(bridge.schemas.codec)::

    u8  version            u8  kind (BodyKind)       u64 t_us
    u8  flags (armed=1, on_ground=2, has_load=4)      u8  system id (0: none)
    3d  position, m, ENU   3d  velocity, m/s, ENU
    4d  attitude quaternion w, x, y, z, body FLU -> world ENU
    3d  angular rate, rad/s, body FLU
    3d  acceleration, m/s^2, world ENU (dv/dt, gravity not included)
    3d  load position, m, ENU         3d  load velocity, m/s, ENU
    b   load mode (vehicles.load.LoadMode; -1 none)   d   cable tension, N
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from bridge.schemas.codec import BIT, F64, I8, U8, U64, Array, Enum, Flags, payload, wire

VERSION = 1


class BodyKind(IntEnum):
    """What a body is; the channel service gives quadrotors four arm antennas (Fig. 3.4)."""

    QUADROTOR = 1
    ROVER = 2
    BASE_STATION = 3
    SENSOR = 4


def _vector(*default: float):
    return wire(Array("<f8", (len(default),)), default_factory=lambda: np.array(default))


def _load_vector():
    return wire(Array("<f8", (3,), present="has_load"), default=None)


@payload(VERSION, what="state", order=(
    "kind", "t_us", "flags", "system_id", "position", "velocity", "attitude_q", "angular_rate", "acceleration",
    "load_position", "load_velocity", "load_mode", "cable_tension_n"))
@dataclass(frozen=True, eq=False)
class BodyState:
    """Ground truth of one body at ``t_us``.

    Attributes
    ----------
    kind : BodyKind
    t_us : int
        Simulated time the state holds for, µs.
    position, velocity : ndarray
        m and m/s, world ENU, shape (3,).
    attitude_q : ndarray
        Unit quaternion (w, x, y, z), body FLU -> world ENU, shape (4,).
    angular_rate : ndarray
        rad/s, body FLU, shape (3,).
    acceleration : ndarray
        m/s^2, world ENU, shape (3,), gravity not included.
    armed, on_ground : bool
    system_id : int
        MAVLink system id, 0 for bodies without an autopilot.
    load_position, load_velocity : ndarray or None
        Cable-suspended load, m and m/s, ENU, shape (3,); None without a load.
    load_mode : int
        ``vehicles.load.LoadMode`` value, -1 without a load.
    cable_tension_n : float
        Cable tension, N.
    """

    kind: BodyKind = wire(Enum(BodyKind, "body kind"))
    t_us: int = wire(U64)
    position: np.ndarray = _vector(0.0, 0.0, 0.0)
    velocity: np.ndarray = _vector(0.0, 0.0, 0.0)
    attitude_q: np.ndarray = _vector(1.0, 0.0, 0.0, 0.0)
    angular_rate: np.ndarray = _vector(0.0, 0.0, 0.0)
    acceleration: np.ndarray = _vector(0.0, 0.0, 0.0)
    armed: bool = wire(BIT, default=False)
    on_ground: bool = wire(BIT, default=True)
    system_id: int = wire(U8, default=0)
    load_position: np.ndarray | None = _load_vector()
    load_velocity: np.ndarray | None = _load_vector()
    load_mode: int = wire(I8, default=-1)
    cable_tension_n: float = wire(F64, default=0.0)
    flags = Flags(armed=1, on_ground=2, has_load=4)

    @property
    def has_load(self) -> bool:
        return self.load_position is not None
