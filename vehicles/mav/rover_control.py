"""The rover's own controller: unicycle (3.3) inputs for its control mode (pure).

Offboard, it passes the setpoint's forward acceleration and turn rate on, or steers along
a ground-velocity setpoint holding its speed (PX4 rover offboard velocity); in every other
mode it brings the rover to rest, heading kept (GND_SPEED_P, GND_MAX_ACC).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from bridge.geometry import heading_from_quaternion, heading_of_vector, wrap_pi
from vehicles.mav.control_mode import ControlMode, Setpoints
from vehicles.mav.position_hold import heading_rate, rover_hold
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

STEER_MIN_SPEED_MPS = 0.05  # a slower velocity setpoint gives no heading to steer along


class RoverController:
    """Speed and heading control of one ground rover.

    Parameters
    ----------
    param : callable
        ``param(name, default)`` reading the live parameter table.
    gravity_mps2 : float
        g, m/s^2 (unused by a rover; the profiles build every controller alike).
    """

    def __init__(self, param: Callable[[str, float], float], gravity_mps2: float = 9.81) -> None:
        self._param = param

    def command(self, t_us: int, control: ControlMode, setpoints: Setpoints,
                snapshot: VehicleSnapshot | None) -> VehicleCommand:
        """The forward acceleration and turn rate at ``t_us``."""
        base = dict(armed=control.armed, mode=control.mode, failsafe=control.failsafe)
        if not control.armed:
            return VehicleCommand(**base)
        if control.offboard:
            rover = setpoints.offboard.rover
            if rover.velocity_mps is not None and snapshot is not None:
                return VehicleCommand(**base, **self._velocity(snapshot, rover.velocity_mps))
            return VehicleCommand(**base, forward_accel_mps2=rover.forward_accel_mps2,
                                  turn_rate_radps=rover.turn_rate_radps)
        if snapshot is None:
            return VehicleCommand(**base)
        accel, turn = rover_hold(snapshot, self._param("GND_SPEED_P", 2.0), self._param("GND_MAX_ACC", 1.0))
        return VehicleCommand(**base, forward_accel_mps2=accel, turn_rate_radps=turn,
                              yaw_rad=heading_from_quaternion(snapshot.attitude_q))

    def _velocity(self, snap: VehicleSnapshot, velocity: tuple[float, float]) -> dict:
        """Unicycle (3.3) inputs tracking a ground velocity: heading along it, speed held."""
        psi = heading_from_quaternion(snap.attitude_q)
        speed_ref = math.hypot(*velocity)
        turn_max = math.radians(self._param("GND_MAX_YAWRATE", 180.0))
        turn = 0.0
        if speed_ref > STEER_MIN_SPEED_MPS:
            course = heading_of_vector(velocity)
            turn = heading_rate(course, psi, self._param("GND_YAW_P", 2.0), turn_max)
            speed_ref *= max(0.0, math.cos(wrap_pi(course - psi)))
        speed = snap.velocity_mps[0] * math.cos(psi) + snap.velocity_mps[1] * math.sin(psi)
        accel_max = self._param("GND_MAX_ACC", 1.0)
        accel = float(np.clip(self._param("GND_SPEED_P", 2.0) * (speed_ref - speed), -accel_max, accel_max))
        return {"forward_accel_mps2": accel, "turn_rate_radps": turn}
