"""The offboard setpoints a vehicle was sent, merged as PX4 merges them (pure, sim time).

Each validated SET_ATTITUDE_TARGET / SET_POSITION_TARGET_* (:mod:`vehicles.mav.commands`)
updates the active setpoint: a field the type mask ignores keeps its previous value. The
time of the newest one tells the commander whether offboard control is alive
(COM_OF_LOSS_T).
"""

from __future__ import annotations

import dataclasses
import math

from vehicles.mav.commands import AttitudeSetpoint, PositionTarget, RoverSetpoint


@dataclasses.dataclass
class AttitudeTarget:
    """The merged quadrotor attitude (or body-rate) setpoint, ENU/FLU."""

    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = math.nan  # tracked heading when yaw_rate_radps is None
    yaw_rate_radps: float | None = 0.0
    thrust_normalized: float = 0.0
    body_rate: tuple[float, float, float] | None = None  # (p, q, r) FLU: rate mode


class OffboardSetpoints:
    """The active offboard setpoint of one vehicle.

    Attributes
    ----------
    attitude : AttitudeTarget
        Quadrotor attitude / body-rate setpoint.
    position : PositionTarget or None
        Quadrotor position / velocity / acceleration setpoint; None while attitude
        setpoints drive it.
    rover : RoverSetpoint
        Rover acceleration and turn rate, or ground velocity.
    last_us : int or None
        Sim time of the newest setpoint, us.
    position_starts : int
        Counts switches to position setpoints (the controller restarts its velocity integral).
    """

    def __init__(self) -> None:
        self.attitude = AttitudeTarget()
        self.position: PositionTarget | None = None
        self.rover = RoverSetpoint(0.0, 0.0)
        self.last_us: int | None = None
        self.position_starts = 0

    def fresh(self, t_us: int, loss_timeout_s: float) -> bool:
        """Whether a setpoint came within ``loss_timeout_s`` (COM_OF_LOSS_T) before ``t_us``."""
        return self.last_us is not None and t_us - self.last_us <= loss_timeout_s * 1e6

    def accept_attitude(self, t_us: int, sp: AttitudeSetpoint) -> None:
        """Merge a validated SET_ATTITUDE_TARGET."""
        q = self.attitude
        self.position = None
        if sp.body_rates:
            # PX4 offboard rate mode: the rates replace the attitude until the next attitude
            q.body_rate = (sp.roll_rate_radps, sp.pitch_rate_radps, sp.yaw_rate_radps)
        elif sp.roll_rad is not None:
            q.body_rate = None
        if sp.roll_rad is not None:
            q.roll_rad, q.pitch_rad, q.yaw_rad = sp.roll_rad, sp.pitch_rad, sp.yaw_rad
        if sp.yaw_rate_radps is not None:
            q.yaw_rate_radps = sp.yaw_rate_radps
        elif sp.yaw_rad is not None:
            q.yaw_rate_radps = None  # track the quaternion's heading
        if sp.thrust_normalized is not None:
            q.thrust_normalized = sp.thrust_normalized
        self.last_us = t_us

    def accept_position(self, t_us: int, target: PositionTarget) -> None:
        """Take a validated position / velocity / acceleration setpoint (quadrotor)."""
        if self.position is None:
            self.position_starts += 1
        self.position = target
        self.last_us = t_us

    def accept_rover(self, t_us: int, sp: RoverSetpoint) -> None:
        """Merge a validated rover setpoint."""
        old = self.rover
        if sp.velocity_mps is not None:
            self.rover = sp
        else:
            self.rover = RoverSetpoint(
                old.forward_accel_mps2 if sp.forward_accel_mps2 is None else sp.forward_accel_mps2,
                old.turn_rate_radps if sp.turn_rate_radps is None else sp.turn_rate_radps)
        self.last_us = t_us
