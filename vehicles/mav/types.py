"""Data crossing the MAVLink endpoint: vehicle snapshots in, commands out (ENU/FLU)."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from bridge.geometry import enu_to_ned, flu_to_frd, quaternion_enu_flu_to_ned_frd
from vehicles.mav.px4_modes import FlightMode


_FLOAT = np.dtype(float)
_SNAPSHOT_FIELDS = (("position_m", 3), ("velocity_mps", 3), ("attitude_q", 4),
                    ("angular_rate_radps", 3), ("specific_force_mps2", 3))


_MAVLINK_FIELDS = ("position_ned_m", "velocity_ned_mps", "attitude_q_ned_frd", "angular_rate_frd_radps",
                   "specific_force_frd_mps2")
ARRAY_ROWS = 8
"""Vehicles from which a participant's snapshots are checked and converted as arrays
(:meth:`VehicleSnapshot.batch`): numpy's per-call cost is paid once, not per vehicle."""


def _mavlink_frames(values: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """The _SNAPSHOT_FIELDS arrays (one vehicle's or a batch's) in world NED and body FRD."""
    position, velocity, attitude, rate, force = values
    return (enu_to_ned(position), enu_to_ned(velocity), quaternion_enu_flu_to_ned_frd(attitude),
            flu_to_frd(rate), flu_to_frd(force))


@dataclasses.dataclass(frozen=True)
class VehicleSnapshot:
    """Ground-truth vehicle state the endpoint reports as telemetry.

    Attributes
    ----------
    position_m : ndarray
        Position of the body origin, m, world ENU, shape (3,).
    velocity_mps : ndarray
        Velocity, m/s, world ENU, shape (3,).
    attitude_q : ndarray
        Unit quaternion (w, x, y, z) rotating body FLU into world ENU, shape (4,).
    angular_rate_radps : ndarray
        Body angular rate, rad/s, body FLU, shape (3,).
    specific_force_mps2 : ndarray
        Accelerometer reading (acceleration minus gravity), m/s^2, body FLU, shape (3,);
        (0, 0, +9.81) at rest.
    landed : bool
        Whether the vehicle rests on the ground (drives EXTENDED_SYS_STATE).
    battery_voltage_v, battery_current_a : float
        Battery voltage, V, and current, A; NaN when not modeled.
    battery_remaining : float
        Remaining charge as a fraction in [0, 1]; NaN when not modeled.
    position_ned_m, velocity_ned_mps, attitude_q_ned_frd, angular_rate_frd_radps, specific_force_frd_mps2 : ndarray
        The same five in MAVLink's frames (world NED, body FRD: bridge.geometry.frames), for
        the telemetry: properties converted when first read; :meth:`batch` converts a large
        batch's at once.
    """

    position_m: np.ndarray
    velocity_mps: np.ndarray
    attitude_q: np.ndarray
    angular_rate_radps: np.ndarray
    specific_force_mps2: np.ndarray
    landed: bool = True
    battery_voltage_v: float = math.nan
    battery_current_a: float = math.nan
    battery_remaining: float = math.nan

    def __post_init__(self) -> None:
        values = []
        for name, _ in _SNAPSHOT_FIELDS:
            value = getattr(self, name)
            if type(value) is not np.ndarray or value.dtype != _FLOAT:  # the participants pass float arrays
                value = np.asarray(value, dtype=float)
                object.__setattr__(self, name, value)
            values.append(value)
        _check_fields(values, ())

    # MAVLink's frames, converted when the telemetry first reads them (bridge.geometry);
    # batch() sets them for a large batch at once
    @functools.cached_property
    def position_ned_m(self) -> np.ndarray:
        return enu_to_ned(self.position_m)

    @functools.cached_property
    def velocity_ned_mps(self) -> np.ndarray:
        return enu_to_ned(self.velocity_mps)

    @functools.cached_property
    def attitude_q_ned_frd(self) -> np.ndarray:
        return quaternion_enu_flu_to_ned_frd(self.attitude_q)

    @functools.cached_property
    def angular_rate_frd_radps(self) -> np.ndarray:
        return flu_to_frd(self.angular_rate_radps)

    @functools.cached_property
    def specific_force_frd_mps2(self) -> np.ndarray:
        return flu_to_frd(self.specific_force_mps2)

    @classmethod
    def batch(cls, position_m: np.ndarray, velocity_mps: np.ndarray, attitude_q: np.ndarray,
              angular_rate_radps: np.ndarray, specific_force_mps2: np.ndarray, landed: np.ndarray,
              battery: dict[str, np.ndarray] | None = None) -> list[VehicleSnapshot]:
        """One snapshot per row of a batch of vehicles: the fields as (N, 3) and (N, 4) arrays,
        ``landed`` (N,), ``battery`` the three battery fields as (N,) arrays (None: not modeled).

        From ``ARRAY_ROWS`` vehicles on, the arrays are checked and converted to MAVLink's
        frames once for the batch, as ``__post_init__`` and the NED/FRD properties do for one
        vehicle (a participant builds N snapshots a step); below, where numpy's per-call cost
        exceeds the per-vehicle formulas, each snapshot is built and converted on its own (the
        same formulas on floats: the same bits). Each snapshot's fields are rows (views) of the
        arrays, so the caller must not mutate them afterwards.
        """
        values = [np.asarray(v, dtype=float) for v in
                  (position_m, velocity_mps, attitude_q, angular_rate_radps, specific_force_mps2)]
        count = len(landed)
        if count < ARRAY_ROWS:
            return [cls(*(value[i] for value in values), landed=bool(landed[i]),
                        **({} if battery is None else {name: float(column[i]) for name, column in battery.items()}))
                    for i in range(count)]
        _check_fields(values, (count,))
        names = [name for name, _ in _SNAPSHOT_FIELDS] + list(_MAVLINK_FIELDS)
        columns = [dict(zip(names, row, strict=True)) for row in zip(*values, *_mavlink_frames(values), strict=True)]
        extra = {"landed": [bool(v) for v in landed]}
        for name in ("battery_voltage_v", "battery_current_a", "battery_remaining"):
            extra[name] = [math.nan] * count if battery is None else [float(v) for v in battery[name]]
        snapshots = []
        for i, fields in enumerate(columns):
            snapshot = cls.__new__(cls)  # checked above: the frozen fields set without __init__
            snapshot.__dict__.update(fields, **{name: column[i] for name, column in extra.items()})
            snapshots.append(snapshot)
        return snapshots

    @classmethod
    def at_rest(cls, position_m: np.ndarray | None = None, yaw_rad: float = 0.0,
                gravity_mps2: float = 9.81) -> "VehicleSnapshot":
        """A vehicle standing still and level on the ground, heading ``yaw_rad`` (ENU)."""
        p = np.zeros(3) if position_m is None else np.asarray(position_m, dtype=float)
        q = np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])
        return cls(p, np.zeros(3), q, np.zeros(3), np.array([0.0, 0.0, gravity_mps2]))


@dataclasses.dataclass(frozen=True)
class VehicleCommand:
    """What the vehicle's low-level controller should track now (ENU/FLU).

    The quadrotor fields are what the AscTec FCU takes (Section 2.6.1): roll, pitch,
    yaw rate and collective thrust. The rover fields are the inputs of the unicycle
    (3.3): forward acceleration ``a_i`` and turn rate ``omega_i``.

    Attributes
    ----------
    armed : bool
        Motors may spin; when False every actuation field is zero.
    mode : FlightMode
        Current PX4 flight mode.
    failsafe : bool
        True after the offboard setpoint-loss failsafe fired (until a new mode is set).
    roll_rad, pitch_rad : float
        z-y-x Euler roll and pitch of body FLU w.r.t. world ENU, rad (positive pitch tilts
        the thrust forward).
    yaw_rate_radps : float
        Body yaw rate about FLU z (up), rad/s, counter-clockwise seen from above.
    thrust_normalized : float
        Collective thrust in [0, 1].
    forward_accel_mps2 : float
        Rover forward acceleration ``a_i`` of (3.3), m/s^2.
    turn_rate_radps : float
        Rover turn rate ``omega_i`` of (3.3), rad/s, ENU (counter-clockwise).
    yaw_rad : float
        Heading of the commanded attitude, rad, ENU (z-x-y yaw (2.48)); informational,
        the FCU tracks ``yaw_rate_radps``. NaN when no heading was ever commanded.
    body_rate_radps : tuple of float or None
        Body-rate setpoint (p, q, r) about body FLU x, y, z, rad/s, of PX4's offboard rate
        mode: the FCU's rate loop tracks it instead of roll and pitch (``yaw_rate_radps``
        is then r). None: attitude mode.
    """

    armed: bool
    mode: FlightMode
    failsafe: bool = False
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rate_radps: float = 0.0
    thrust_normalized: float = 0.0
    forward_accel_mps2: float = 0.0
    turn_rate_radps: float = 0.0
    yaw_rad: float = math.nan
    body_rate_radps: tuple[float, float, float] | None = None


def _check_fields(values: list[np.ndarray], batch: tuple[int, ...]) -> None:
    """Refuse snapshot fields (in _SNAPSHOT_FIELDS order, float arrays of shape ``batch`` +
    the field's) of the wrong shape, not finite, or with a quaternion that is not unit."""
    names = [name for name, _ in _SNAPSHOT_FIELDS]
    for name, (_, size), value in zip(names, _SNAPSHOT_FIELDS, values, strict=True):
        if value.shape != batch + (size,):
            raise ValueError(f"VehicleSnapshot.{name} must have shape {batch + (size,)}, got {value!r}")
    if not np.isfinite(np.concatenate(values, axis=-1)).all():
        for name, value in zip(names, values, strict=True):
            if not np.isfinite(value).all():
                raise ValueError(f"VehicleSnapshot.{name} must be finite, got {value!r}")
    q = values[2]
    norm = np.sqrt(np.einsum("...i,...i->...", q, q))
    if (np.abs(norm - 1.0) > 1e-3).any():
        raise ValueError(f"VehicleSnapshot.attitude_q must be a unit quaternion (|q| = {norm})")
