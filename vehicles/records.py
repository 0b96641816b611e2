"""The vehicles' CSV records: ``<body>.csv`` of a quadrotor, a rover, a point-mass receiver.

Each is the one declaration of its file's columns (bridge.records); the participants write
the same values in field order every step (:meth:`bridge.timeseries.TimeSeriesWriter.write`).
"""

from __future__ import annotations

from bridge.records import column, record

_BOOL = "1/0"


@record
class QuadrotorRecord:
    """``<body>.csv`` of a quadrotor: one row per bus step, the state at the step's end."""

    t_s: float = column("sim time the state holds for (the end of the step; first row step_s)", unit="s")
    x_m: float = column("position x", unit="m", frame="ENU")
    y_m: float = column("position y", unit="m", frame="ENU")
    z_m: float = column("position z", unit="m", frame="ENU")
    vx_mps: float = column("velocity x", unit="m/s", frame="ENU")
    vy_mps: float = column("velocity y", unit="m/s", frame="ENU")
    vz_mps: float = column("velocity z", unit="m/s", frame="ENU")
    roll_rad: float = column("roll of (2.48), body FLU -> world ENU (bridge.geometry.euler_zxy_from_rotation), "
                             "in [-pi/2, pi/2]", unit="rad")
    pitch_rad: float = column("pitch of (2.48), in (-pi, pi]", unit="rad")
    yaw_rad: float = column("yaw of (2.48), in (-pi, pi]", unit="rad")
    thrust_cmd_n: float = column("collective thrust command", unit="N")
    armed: bool = column("armed", unit=_BOOL)
    on_ground: bool = column("resting on the ground", unit=_BOOL)
    load_x_m: float = column("load position x (nan without a load)", unit="m", frame="ENU")
    load_y_m: float = column("load position y (nan without a load)", unit="m", frame="ENU")
    load_z_m: float = column("load position z (nan without a load)", unit="m", frame="ENU")
    load_mode: int = column("vehicles.load.LoadMode: -1 DETACHED (or no load), 0 SETUP, 1 PULL, 2 RAISE, 3 SLACK")
    tension_n: float = column("cable tension", unit="N")


@record
class RoverRecord:
    """``<body>.csv`` of a rover: one row per bus step, the state at the step's end."""

    t_s: float = column("sim time the state holds for (the end of the step)", unit="s")
    x_m: float = column("position x", unit="m", frame="ENU")
    y_m: float = column("position y", unit="m", frame="ENU")
    heading_rad: float = column("heading, from x east towards y north", unit="rad", frame="ENU")
    speed_mps: float = column("forward speed", unit="m/s")
    accel_cmd_mps2: float = column("commanded forward acceleration", unit="m/s²")
    turn_cmd_radps: float = column("commanded turn rate", unit="rad/s")
    armed: bool = column("armed", unit=_BOOL)


@record
class PointMassReceiverRecord:
    """``<name>.csv`` of the point-mass optical receiver (Sec. 4.2.5): one row per bus step."""

    t_s: float = column("sim time at the step's end", unit="s")
    x_m: float = column("position x", unit="m", frame="ENU")
    y_m: float = column("position y", unit="m", frame="ENU")
    heading_rad: float = column("heading theta, from x east towards y north", unit="rad", frame="ENU")
    omega_radps: float = column("turn rate of the profile", unit="rad/s")
