"""``mocap/<name>``: one motion-capture sample of a body (and its load marker), version 1.

Published by a vehicle at the motion-capture rate of its realism profile (every bus step
with ``ideal``), after the profile's latency, with the profile's noise
(vehicles.noise.mocap). This is what a mission observes of a body, as the dissertation's
experiments saw only the Vicon stream (Sec. 2.6.2): a pose, no velocity. The exact state
stays on ``state/<name>`` (bridge.schemas.state) for logging and the channel service.

Fixed binary layout (little endian), 91 bytes, declared by the fields of :class:`MocapSample`
(bridge.schemas.codec)::

    u8  version   u64 t_us (when the pose was true)   u64 delivered_us (when it was sent)
    u8  flags (has_load=1)
    3d  position, m, ENU   4d  attitude quaternion w, x, y, z, body FLU -> world ENU
    3d  load position, m, ENU (zeros without a load)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.schemas.codec import U64, Array, Flags, payload, wire

VERSION = 1


@payload(VERSION, what="mocap",
         order=("t_us", "delivered_us", "flags", "position", "attitude_q", "load_position"))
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

    t_us: int = wire(U64)
    delivered_us: int = wire(U64)
    position: np.ndarray = wire(Array("<f8", (3,)))
    attitude_q: np.ndarray = wire(Array("<f8", (4,)))
    load_position: np.ndarray | None = wire(Array("<f8", (3,), present="has_load"), default=None)
    flags = Flags(has_load=1)

    @property
    def has_load(self) -> bool:
        return self.load_position is not None

    @property
    def latency_us(self) -> int:
        return self.delivered_us - self.t_us
