"""Vehicle kinds as data: what each kind of MAVLink vehicle is, accepts and reports.

The endpoint, its commander and the participants ask a :class:`VehicleProfile` instead
of comparing kind names; a new kind is one more entry in :data:`PROFILES`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from bridge.schemas.state import BodyKind
from vehicles.mav.control_mode import VehicleController
from vehicles.mav.multicopter_control import MulticopterController
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.rover_control import RoverController


@dataclass(frozen=True)
class VehicleProfile:
    """One kind of vehicle behind a PX4-like endpoint (docs/mavlink.md, "Modes").

    Attributes
    ----------
    name : str
        Kind name used in scenarios and in ``px4_defaults.toml [params.<name>]``.
    mav_type : int
        MAV_TYPE reported in HEARTBEAT.
    body_kind : BodyKind
        What its ground-truth ``state/<name>`` says it is.
    enterable_modes : tuple of FlightMode
        Modes a DO_SET_MODE / SET_MODE may switch it to.
    setpoint_messages : tuple of str
        The offboard setpoint messages it takes (the others are refused).
    multicopter : bool
        Whether it flies: NAV_TAKEOFF / NAV_LAND, the Land failsafe action and the
        roll/pitch/yaw-rate/thrust command (else forward acceleration and turn rate, (3.3)).
    controller : callable
        Builds its controller from ``param(name, default)`` and g (m/s^2): what turns the
        control mode and setpoints into the vehicle command.
    """

    name: str
    mav_type: int
    body_kind: BodyKind
    enterable_modes: tuple[FlightMode, ...]
    setpoint_messages: tuple[str, ...]
    multicopter: bool
    controller: Callable[[Callable[[str, float], float], float], VehicleController]


QUADROTOR = VehicleProfile(
    "quadrotor", mavlink.MAV_TYPE_QUADROTOR, BodyKind.QUADROTOR,
    (FlightMode.POSCTL, FlightMode.AUTO_LOITER, FlightMode.AUTO_TAKEOFF, FlightMode.AUTO_LAND,
     FlightMode.OFFBOARD, FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL),
    ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"),
    multicopter=True, controller=MulticopterController)
ROVER = VehicleProfile(
    "rover", mavlink.MAV_TYPE_GROUND_ROVER, BodyKind.ROVER,
    (FlightMode.POSCTL, FlightMode.AUTO_LOITER, FlightMode.OFFBOARD),
    ("SET_POSITION_TARGET_LOCAL_NED",), multicopter=False, controller=RoverController)
PROFILES = {profile.name: profile for profile in (QUADROTOR, ROVER)}


def vehicle_profile(kind: str | VehicleProfile) -> VehicleProfile:
    """The profile named ``kind`` (a profile is returned as is).

    Raises
    ------
    ValueError
        For a name that is not in :data:`PROFILES`.
    """
    if isinstance(kind, VehicleProfile):
        return kind
    try:
        return PROFILES[kind]
    except (KeyError, TypeError):
        raise ValueError(f"vehicle kind must be one of {tuple(PROFILES)}, not {kind!r}") from None
