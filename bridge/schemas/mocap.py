"""``mocap/<name>``: one motion-capture sample of a body (and its load marker), version 1.

Published by a vehicle at the motion-capture rate of its realism profile (every bus step
with ``ideal``), after the profile's latency, with the profile's noise
(vehicles.noise.mocap). This is what a mission observes of a body, as the dissertation's
experiments saw only the Vicon stream (Sec. 2.6.2): a pose, no velocity. The exact state
stays on ``state/<name>`` (bridge.schemas.state) for logging and the channel service.

Fixed binary layout (little endian), 91 bytes::

    u8  version   u64 t_us (when the pose was true)   u64 delivered_us (when it was sent)
    u8  flags (has_load=1)
    3d  position, m, ENU   4d  attitude quaternion w, x, y, z, body FLU -> world ENU
    3d  load position, m, ENU (zeros without a load)
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from bridge.schemas.clock import SchemaError

VERSION = 1
_LAYOUT = struct.Struct("<BQQB3d4d3d")
_HAS_LOAD = 1


@dataclass(frozen=True, eq=False)
class MocapSample:
    """One motion-capture sample.

    Attributes
    ----------
    t_us : int
        Simulated time the pose was true, µs (the camera exposure).
    delivered_us : int
        Simulated time it was published, µs (t_us plus the system's latency).
    position : ndarray
        Body origin, m, world ENU, shape (3,).
    attitude_q : ndarray
        Unit quaternion (w, x, y, z), body FLU -> world ENU, shape (4,).
    load_position : ndarray or None
        The load's marker, m, world ENU, shape (3,); None without a load.
    """

    t_us: int
    delivered_us: int
    position: np.ndarray
    attitude_q: np.ndarray
    load_position: np.ndarray | None = None

    @property
    def latency_us(self) -> int:
        return self.delivered_us - self.t_us

    def encode(self) -> bytes:
        has_load = self.load_position is not None
        load = self.load_position if has_load else np.zeros(3)
        values = np.concatenate((self.position, self.attitude_q, load), dtype=float)
        return _LAYOUT.pack(VERSION, self.t_us, self.delivered_us, _HAS_LOAD * has_load, *values)

    @classmethod
    def decode(cls, data: bytes) -> MocapSample:
        if len(data) != _LAYOUT.size:
            raise SchemaError(f"mocap message of {len(data)} bytes, expected {_LAYOUT.size}")
        fields = _LAYOUT.unpack(data)
        if fields[0] != VERSION:
            raise SchemaError(f"mocap has schema version {fields[0]}, expected {VERSION}")
        values = np.array(fields[4:], dtype=float)
        return cls(fields[1], fields[2], values[0:3], values[3:7],
                   values[7:10] if fields[3] & _HAS_LOAD else None)
