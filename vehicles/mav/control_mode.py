"""What flies the vehicle now: the commander's decision and the setpoints a controller tracks.

PX4 splits its autopilot into a commander that decides (armed, navigation state, failsafe:
``vehicle_status`` and ``vehicle_control_mode``), a navigator that turns the plan into a
position setpoint, and controllers that track a setpoint. :class:`ControlMode` is the
commander's record, :class:`Setpoints` what the controller may track, and
:class:`VehicleController` the one method each controller kind has.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from vehicles.mav.offboard import OffboardSetpoints
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

TAKEOFF_ACCEPTANCE_M = 0.2
"""m: a takeoff is complete this close to its altitude; on the ground with a target no higher
than this above, the vehicle idles."""
NAVIGATED_MODES = (FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL)
"""Modes in which the navigator's mission or return reference is flown."""


@dataclasses.dataclass(frozen=True)
class ControlMode:
    """The commander's decision at one instant (PX4 ``vehicle_status`` + ``vehicle_control_mode``).

    Attributes
    ----------
    armed : bool
        Motors may spin.
    mode : FlightMode
        Current flight mode (PX4 navigation state).
    failsafe : bool
        The offboard setpoint-loss failsafe fired (until a new mode is set), or a battery
        failsafe holds (while armed).
    entry : int
        Counts mode entries (a mode entered again counts again): a controller restarts its
        integrators when it changes.
    """

    armed: bool
    mode: FlightMode
    failsafe: bool
    entry: int = 0

    @property
    def offboard(self) -> bool:
        """Offboard setpoints drive the vehicle (PX4 ``flag_control_offboard_enabled``)."""
        return self.mode is FlightMode.OFFBOARD

    @property
    def navigated(self) -> bool:
        """The navigator's Mission or Return reference drives the vehicle."""
        return self.mode in NAVIGATED_MODES

    def idle_command(self) -> VehicleCommand:
        """The command with no actuation: armed, mode and failsafe only."""
        return VehicleCommand(armed=self.armed, mode=self.mode, failsafe=self.failsafe)


@dataclasses.dataclass(frozen=True)
class HoldTarget:
    """Where a hold mode (Hold, Position, Takeoff, Land) keeps the vehicle.

    position_m : ndarray, m, ENU, shape (3,); yaw_rad : heading, rad, ENU.
    """

    position_m: np.ndarray
    yaw_rad: float


@dataclasses.dataclass(frozen=True)
class NavTarget:
    """The navigator's reference for the position controller (world ENU).

    position_m : ndarray, m, shape (3,); yaw_rad : heading, rad, ENU; cruise_mps : bound on
    the horizontal speed, m/s; landing : descend at MPC_LAND_SPEED over position_m's x, y;
    velocity_mps : feed-forward velocity, m/s, shape (3,) (the leg profile's).
    """

    position_m: np.ndarray
    yaw_rad: float
    cruise_mps: float
    landing: bool = False
    velocity_mps: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))


@dataclasses.dataclass(frozen=True)
class Setpoints:
    """Every reference a controller may track now; :class:`ControlMode` says which."""

    offboard: OffboardSetpoints
    hold: HoldTarget | None = None
    navigator: NavTarget | None = None


class VehicleController(Protocol):
    """One kind of vehicle's controller (chosen by its profile): pure, sim time."""

    def command(self, t_us: int, control: ControlMode, setpoints: Setpoints,
                snapshot: VehicleSnapshot | None) -> VehicleCommand:
        """The command the physics should track at ``t_us``."""
