"""``state/<name>``: ground-truth state of one body (the "mocap" stream), version 1.

Published by every vehicle and fixed node after each bus step, stamped with the simulated
time it holds for. World frame ENU (z up), body frame FLU; MAVLink's NED lives only in
:mod:`bridge.geometry.frames`. The channel service reads it to place radios; missions read
it as the dissertation's motion-capture system (100 Hz at the default 10 ms bus step). For
the rotation matrix use ``bridge.geometry.rotation_from_quaternion(state.attitude_q)``.

Fixed binary layout (little endian), 197 bytes::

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

import struct
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from bridge.schemas.clock import SchemaError

VERSION = 1
_LAYOUT = struct.Struct("<BBQBB3d3d4d3d3d3d3dbd")

_ARMED, _ON_GROUND, _HAS_LOAD = 1, 2, 4


class BodyKind(IntEnum):
    """What a body is; the channel service gives quadrotors four arm antennas (Fig. 3.4)."""

    QUADROTOR = 1
    ROVER = 2
    BASE_STATION = 3
    SENSOR = 4


def _vec(n: int) -> np.ndarray:
    return np.zeros(n)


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

    kind: BodyKind
    t_us: int
    position: np.ndarray = field(default_factory=lambda: _vec(3))
    velocity: np.ndarray = field(default_factory=lambda: _vec(3))
    attitude_q: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    angular_rate: np.ndarray = field(default_factory=lambda: _vec(3))
    acceleration: np.ndarray = field(default_factory=lambda: _vec(3))
    armed: bool = False
    on_ground: bool = True
    system_id: int = 0
    load_position: np.ndarray | None = None
    load_velocity: np.ndarray | None = None
    load_mode: int = -1
    cable_tension_n: float = 0.0

    @property
    def has_load(self) -> bool:
        return self.load_position is not None

    def encode(self) -> bytes:
        flags = (_ARMED * self.armed) | (_ON_GROUND * self.on_ground) | (_HAS_LOAD * self.has_load)
        load_p = self.load_position if self.has_load else _vec(3)
        load_v = self.load_velocity if self.load_velocity is not None else _vec(3)
        vectors = (self.position, self.velocity, self.attitude_q, self.angular_rate, self.acceleration,
                   load_p, load_v)
        values = np.concatenate(vectors, dtype=float)
        return _LAYOUT.pack(VERSION, int(self.kind), self.t_us, flags, self.system_id, *values,
                            self.load_mode, float(self.cable_tension_n))

    @classmethod
    def decode(cls, data: bytes) -> BodyState:
        if len(data) != _LAYOUT.size:
            raise SchemaError(f"state message of {len(data)} bytes, expected {_LAYOUT.size}")
        fields = _LAYOUT.unpack(data)
        if fields[0] != VERSION:
            raise SchemaError(f"state has schema version {fields[0]}, expected {VERSION}")
        try:
            kind = BodyKind(fields[1])
        except ValueError as exc:
            raise SchemaError(f"state has unknown body kind {fields[1]}") from exc
        values = np.array(fields[5:-2], dtype=float)
        flags = fields[3]
        has_load = bool(flags & _HAS_LOAD)
        return cls(
            kind=kind,
            t_us=fields[2],
            position=values[0:3],
            velocity=values[3:6],
            attitude_q=values[6:10],
            angular_rate=values[10:13],
            acceleration=values[13:16],
            armed=bool(flags & _ARMED),
            on_ground=bool(flags & _ON_GROUND),
            system_id=fields[4],
            load_position=values[16:19] if has_load else None,
            load_velocity=values[19:22] if has_load else None,
            load_mode=fields[-2],
            cable_tension_n=fields[-1],
        )
