"""Commanding the relays mission's vehicles through MAVLink (vehicles.mav.client.VehicleClient).

:class:`RoverDriver` drives a ground sensor, the unicycle (3.3), with the control vector
u_si = [a_i, omega_i] of (3.11): arm (in Hold), switch to OFFBOARD, then stream
``rover_setpoint`` (forward acceleration, turn rate) every step, clipped to the vehicle's
GND_MAX_ACC / GND_MAX_YAWRATE (the vehicle refuses larger values).

:class:`RelayFlight` flies an aerial relay, the double integrator (3.4) q_r'' = u_r: the
caller's desired horizontal acceleration plus an altitude hold at the relay's fixed height
(Sec. 3.1.1: "r moves at a safe fixed height") is turned into roll, pitch and thrust by
dynamic inversion (2.49)-(2.50) (:func:`mission.lift.cascade.invert_dynamics`) and sent as
SET_ATTITUDE_TARGET (yaw rate holds heading 0). Phases: ``PREFLIGHT`` (idle setpoints, arm,
OFFBOARD), ``TAKEOFF`` (minimum-jerk climb to the height, horizontal position held where
it stood), ``FLYING`` (from the first pose within ``height_tolerance_m`` below the height: the
caller's acceleration; the sensors start on the same rule, :func:`relay_at_height`). No zenoh and no clock: the caller hands in each step's frames and time and
publishes what :meth:`step` returns on ``in_key``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.lift.cascade import CascadeGains, invert_dynamics
from mission.relays.observe import BodyView, heading_of
from vehicles.mav.client import OffboardHandshake, VehicleClient

MISSION_SYSID = 190  # PX4's companion-computer system id range, as mission.takeoff_hold


class Phase(enum.IntEnum):
    PREFLIGHT = 0
    TAKEOFF = 1
    FLYING = 2


class RoverDriver:
    """A ground sensor commanded by acceleration and turn rate (module docstring).

    Parameters
    ----------
    target_system : int
        MAVLink system id of the rover.
    max_accel : float
        |a_i| bound, m/s^2 (the vehicle's GND_MAX_ACC, 1.0 by default).
    max_turn_rate : float
        |omega_i| bound, rad/s (below GND_MAX_YAWRATE, 180 deg/s, and the physics' 3 rad/s).
    """

    def __init__(self, target_system: int, max_accel: float = 1.0, max_turn_rate: float = 3.0,
                 system_id: int = MISSION_SYSID) -> None:
        self.mav = VehicleClient(target_system, system_id=system_id)
        self.in_key, self.out_key = self.mav.in_key, self.mav.out_key
        self.max_accel, self.max_turn_rate = max_accel, max_turn_rate
        self._handshake = OffboardHandshake(self.mav)
        self.ready = False
        self.last_command = (0.0, 0.0)

    def step(self, t_us: int, frames: bytes, accel: float = 0.0, turn_rate: float = 0.0) -> bytes:
        """Frames to send this step; the command acts only once OFFBOARD is accepted."""
        self.mav.receive(frames, t_us)
        self.ready = self._handshake.advance()
        if not self.ready:
            accel, turn_rate = 0.0, 0.0
        a = float(np.clip(accel, -self.max_accel, self.max_accel))
        w = float(np.clip(turn_rate, -self.max_turn_rate, self.max_turn_rate))
        self.mav.rover_setpoint(t_us, a, w)
        self.last_command = (a, w)
        return self.mav.take_frames()

    @property
    def refused(self) -> list[str]:
        return self._handshake.refused


@dataclass(frozen=True)
class RelayFlightConfig:
    """How a relay quadrotor is flown.

    Attributes
    ----------
    height_m : float
        The relay's fixed flight height, m.
    max_total_thrust_n : float
        Thrust of normalized command 1, N (the vehicle's 4 f_max).
    quad_mass : float
        m_q for the inversion (2.50), kg (Table 4.4).
    takeoff_s : float
        Duration of the minimum-jerk climb, s.
    height_tolerance_m : float
        FLYING from the first pose at or above height_m minus this, m.
    k_p, k_v, k_i : float
        Altitude hold: a_z = a_ref + k_v (v_ref - v_z) + k_p (z_ref - z) + k_i int(z_ref - z).
    integral_limit : float
        Clamp of k_i times the integral, m/s^2 (anti-windup).
    k_hold_p, k_hold_v : float
        Horizontal position hold during the climb, 1/s^2 and 1/s.
    k_yaw : float
        Yaw hold, 1/s: yaw rate -k_yaw psi.
    max_tilt : float
        Tilt limit of the inversion, rad.
    max_horizontal_accel : float
        Clamp on the caller's horizontal acceleration, m/s^2.
    gravity : float
    step_s : float
        The bus step, s (the integral's sample time).
    drag_n_s_per_m : float
        Horizontal linear (rotor) drag the inversion compensates, N s/m: the commanded
        force gets + drag v_xy, so the flown vehicle is the double integrator (3.4)
        (0: (2.50) as printed, no drag model).
    """

    height_m: float
    max_total_thrust_n: float
    quad_mass: float = 0.531
    takeoff_s: float = 3.0
    height_tolerance_m: float = 0.05
    k_p: float = 9.0
    k_v: float = 6.0
    k_i: float = 4.0
    integral_limit: float = 4.0
    k_hold_p: float = 4.0
    k_hold_v: float = 4.0
    k_yaw: float = 1.0
    max_tilt: float = 0.5
    max_horizontal_accel: float = 3.0
    gravity: float = 9.81
    step_s: float = 0.01
    drag_n_s_per_m: float = 0.0
    inversion: CascadeGains = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "inversion", CascadeGains(np.zeros(3), np.zeros(3), k_yaw=self.k_yaw,
                                                           max_tilt=self.max_tilt))


def minimum_jerk(z0: float, z1: float, duration_s: float, t_s: float) -> tuple[float, float, float]:
    """Position, velocity and acceleration of the minimum-jerk move z0 -> z1 at t_s."""
    tau = min(max(t_s / duration_s, 0.0), 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration_s
    dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration_s**2
    return z0 + (z1 - z0) * s, (z1 - z0) * ds, (z1 - z0) * dds


class RelayFlight:
    """An aerial relay flown by desired acceleration (module docstring)."""

    def __init__(self, target_system: int, config: RelayFlightConfig, system_id: int = MISSION_SYSID) -> None:
        self.config = config
        self.mav = VehicleClient(target_system, system_id=system_id)
        self.in_key, self.out_key = self.mav.in_key, self.mav.out_key
        self._handshake = OffboardHandshake(self.mav)
        self.phase = Phase.PREFLIGHT
        self._takeoff_t0_us = 0
        self._start: NDArray[np.float64] | None = None
        self._integral = 0.0
        self.flying_since_us: int | None = None
        self.last_accel = np.zeros(3)

    @property
    def flying(self) -> bool:
        return self.phase == Phase.FLYING

    @property
    def refused(self) -> list[str]:
        return self._handshake.refused

    def step(self, t_us: int, frames: bytes, view: BodyView | None,
             horizontal_accel: ArrayLike | None = None) -> bytes:
        """Frames to send this step.

        ``horizontal_accel`` (m/s^2, x-y, shape (2,) or (3,) whose z is ignored) is u_r of
        (3.4) once FLYING; before, the relay holds where it stood.
        """
        c = self.config
        self.mav.receive(frames, t_us)
        if view is None or self.phase == Phase.PREFLIGHT:
            self.mav.attitude_setpoint(t_us, 0.0, 0.0, 0.0, 0.0, 0.0)
            if view is not None and self._handshake.advance():
                self.phase, self._takeoff_t0_us = Phase.TAKEOFF, t_us
                self._start = view.position.copy()
            return self.mav.take_frames()
        p, v = view.position, view.velocity
        t = (t_us - self._takeoff_t0_us) * 1e-6
        z_ref, vz_ref, az_ref = minimum_jerk(float(self._start[2]), c.height_m, c.takeoff_s, t)
        if self.phase == Phase.TAKEOFF and p[2] >= c.height_m - c.height_tolerance_m:
            self.phase, self.flying_since_us = Phase.FLYING, t_us
        if self.phase == Phase.FLYING and horizontal_accel is not None:
            a_xy = np.asarray(horizontal_accel, float)[:2]
        else:
            a_xy = c.k_hold_p * (self._start[:2] - p[:2]) - c.k_hold_v * v[:2]
        a_xy = a_xy + (c.drag_n_s_per_m / c.quad_mass) * v[:2]
        norm = math.hypot(*a_xy)
        if norm > c.max_horizontal_accel:
            a_xy = a_xy * (c.max_horizontal_accel / norm)
        error = z_ref - float(p[2])
        if p[2] > float(self._start[2]) + 0.02:  # integrate only once off the ground
            bound = c.integral_limit / c.k_i if c.k_i > 0 else 0.0
            self._integral = min(max(self._integral + error * c.step_s, -bound), bound)
        a_z = az_ref + c.k_v * (vz_ref - float(v[2])) + c.k_p * error + c.k_i * self._integral
        accel = np.array([a_xy[0], a_xy[1], a_z])
        yaw = heading_of(view.attitude_q)
        roll, pitch, thrust = invert_dynamics(accel, np.zeros(3), c.quad_mass, yaw, c.gravity, c.inversion)
        self.last_accel = accel
        self.mav.attitude_setpoint(t_us, roll, pitch, None, -c.k_yaw * yaw,
                                   min(max(thrust / c.max_total_thrust_n, 0.0), 1.0))
        return self.mav.take_frames()


def relay_at_height(view: BodyView | None, height_m: float, tolerance_m: float = 0.05) -> bool:
    """The start rule of the mission: the relay's pose is within ``tolerance_m`` below its height."""
    return view is not None and float(view.position[2]) >= height_m - tolerance_m
