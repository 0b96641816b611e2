"""A ground rover commanded by forward acceleration and turn rate through MAVLink.

:class:`RoverDriver` drives the unicycle (3.3) with the control vector u = [a, omega] of
(3.11): arm (in Hold), switch to OFFBOARD (:class:`mission.kit.link.OffboardLink`), then
stream ``rover_setpoint`` (forward acceleration, turn rate) every step, clipped to the
vehicle's GND_MAX_ACC / GND_MAX_YAWRATE (the vehicle refuses larger values). Until
OFFBOARD is accepted it streams zeros. No zenoh and no clock: the caller hands in each
step's frames and time and publishes what :meth:`RoverDriver.step` returns on ``in_key``.
"""

from __future__ import annotations

import numpy as np

from mission.kit.link import MISSION_SYSID, OffboardLink


class RoverDriver:
    """A ground vehicle commanded by acceleration and turn rate (module docstring).

    Parameters
    ----------
    target_system : int
        MAVLink system id of the rover.
    max_accel : float
        |a| bound, m/s^2 (the vehicle's GND_MAX_ACC, 1.0 by default).
    max_turn_rate : float
        |omega| bound, rad/s (below GND_MAX_YAWRATE, 180 deg/s, and the physics' 3 rad/s).
    system_id : int
        The mission's own MAVLink system id.
    """

    def __init__(self, target_system: int, max_accel: float = 1.0, max_turn_rate: float = 3.0,
                 system_id: int = MISSION_SYSID) -> None:
        self.link = OffboardLink(target_system, system_id=system_id)
        self.mav = self.link.mav
        self.in_key, self.out_key = self.link.in_key, self.link.out_key
        self.max_accel, self.max_turn_rate = max_accel, max_turn_rate
        self.ready = False
        self.last_command = (0.0, 0.0)

    def step(self, t_us: int, frames: bytes, accel: float = 0.0, turn_rate: float = 0.0) -> bytes:
        """Frames to send this step; the command acts only once OFFBOARD is accepted."""
        self.link.receive(frames, t_us)
        self.ready = self.link.advance()
        if not self.ready:
            accel, turn_rate = 0.0, 0.0
        a = float(np.clip(accel, -self.max_accel, self.max_accel))
        w = float(np.clip(turn_rate, -self.max_turn_rate, self.max_turn_rate))
        self.mav.rover_setpoint(t_us, a, w)
        self.last_command = (a, w)
        return self.link.take_frames()

    @property
    def refused(self) -> list[str]:
        return self.link.refused
