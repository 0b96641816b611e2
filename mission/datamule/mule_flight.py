"""Flying the data mule through MAVLink (vehicles.mav.client.VehicleClient).

Phases (bus time):

``PREFLIGHT``  idle setpoints, arm, OFFBOARD (each to its COMMAND_ACK).
``TAKEOFF``    minimum-jerk climb from the pad to the start height, x-y held at the pad;
               altitude PID + dynamic inversion (2.49)-(2.50) sent as attitude/thrust.
``SETTLE``     hold the start position, so the search starts from rest and the
               hover-thrust estimate has converged.
``SEARCH``     the dissertation's controller (4.39)-(4.42) for the desired direction the
               caller hands in (mu or zero, Sec. 4.3.3), sent as body-rate/thrust setpoints
               (PX4 offboard rate mode; :mod:`mission.datamule.mule_control`).

Hover (v = 0 while O > tau_OW): (4.39)-(4.41) as printed (a = -r_dot); with
``hover_height_hold`` the vertical term of (4.42) is a height hold at the height where
the hover began, F / m_q = g + k_hover_p (z_h - z) - k_hover_d z_dot, instead of
g + k_v a_z: with k_v = 0.01 (a 100 s time constant) a mule that passes tau_OW while
descending keeps descending onto the sensor (decision 7 of docs/datamule.md, Part B).

Ground clearance (not in the text, whose simulations have no ground): while searching,
the specific thrust is at least that of a height floor at ``min_height_m`` above the pad,
g + k_hover_p (h_min - z) - k_hover_d z_dot; above the floor, descending slowly, (4.42)
alone acts (decision 8).

The takeoff and settle are not in the text (its simulations start in the air at rest);
they stand for getting there. t = 0 of Sec. 4.3.4 is the start of ``SEARCH``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mission.datamule.mule_control import HoverThrustEstimator, MuleCommand, MuleGains, mule_command, zxy_euler
from mission.lift.cascade import CascadeGains, invert_dynamics
from mission.relays.observe import BodyView
from mission.relays.vehicle_control import minimum_jerk
from vehicles.mav.client import OffboardHandshake, VehicleClient
from vehicles.so3 import rotation_from_quaternion

MISSION_SYSID = 190  # PX4's companion-computer system id range


class Phase(enum.IntEnum):
    PREFLIGHT = 0
    TAKEOFF = 1
    SETTLE = 2
    SEARCH = 3


@dataclass(frozen=True)
class FlightConfig:
    """How the mule gets to its start and flies the search.

    Attributes
    ----------
    height_m : float
        Start height of the search, m.
    takeoff_s, settle_s : float
        Minimum-jerk climb and hold at the start, s.
    max_total_thrust_n : float
        Thrust of normalised command 1, N (the vehicle's 4 f_max, nominal).
    quad_mass : float
        m_q, kg (Table 4.4).
    gains : MuleGains
        (4.39)-(4.42), Table 4.4.
    hte_tau_s : float
        Forgetting time constant of the hover-thrust estimate, s.
    hte_delay_steps : int
        Command-to-measurement delay of the estimate, bus steps.
    k_p, k_d, k_i : float
        Altitude PID of takeoff and settle, 1/s^2, 1/s, 1/s^3.
    k_hold_p, k_hold_d : float
        Horizontal hold of takeoff and settle, 1/s^2, 1/s.
    k_yaw : float
        Yaw hold of takeoff and settle, 1/s.
    hover_height_hold : bool
        Hold the height where a hover began (module docstring); False: (4.42) as printed.
    k_hover_p, k_hover_d : float
        Gains of that height hold and of the ground-clearance floor, 1/s^2 and 1/s.
    min_height_m : float or None
        Ground-clearance floor above the pad while searching, m (None: none).
    step_s, gravity : float
    """

    height_m: float
    takeoff_s: float
    settle_s: float
    max_total_thrust_n: float
    quad_mass: float = 0.531
    gains: MuleGains = MuleGains()
    hte_tau_s: float = 3.0
    hte_delay_steps: int = 5
    k_p: float = 9.0
    k_d: float = 6.0
    k_i: float = 4.0
    k_hold_p: float = 4.0
    k_hold_d: float = 4.0
    k_yaw: float = 1.0
    hover_height_hold: bool = True
    k_hover_p: float = 1.0
    k_hover_d: float = 2.0
    min_height_m: float | None = 1.0
    step_s: float = 0.01
    gravity: float = 9.81


class MuleFlight:
    """The mule's MAVLink side (module docstring). No zenoh, no clock: frames in, frames out."""

    def __init__(self, target_system: int, config: FlightConfig, system_id: int = MISSION_SYSID) -> None:
        self.config = config
        self.mav = VehicleClient(target_system, system_id=system_id)
        self.in_key, self.out_key = self.mav.in_key, self.mav.out_key
        c = config
        k0 = c.max_total_thrust_n / c.quad_mass  # nominal thrust map: m/s^2 per unit command
        self.hte = HoverThrustEstimator(k0, c.hte_tau_s, c.step_s, c.hte_delay_steps, c.gravity)
        self.phase = Phase.PREFLIGHT
        self._handshake = OffboardHandshake(self.mav)
        self._t0_us = 0
        self.pad: np.ndarray | None = None
        self.yaw_ref = 0.0
        self.search_since_us: int | None = None
        self.search_start: np.ndarray | None = None
        self._integral = 0.0
        self._last_vz: float | None = None
        self.last_command: MuleCommand | None = None
        self.last_thrust = 0.0
        self.hover_height: float | None = None
        self.floor_active = False

    @property
    def refused(self) -> list[str]:
        return self._handshake.refused

    def _estimate(self, view: BodyView) -> None:
        """Feed the hover-thrust estimate one airborne acceleration sample."""
        vz = float(view.velocity[2])
        if self._last_vz is not None and self.pad is not None and view.position[2] > self.pad[2] + 0.1:
            self.hte.update((vz - self._last_vz) / self.config.step_s, self.config.gravity)
        self._last_vz = vz

    def step(self, t_us: int, frames: bytes, view: BodyView | None, direction: ArrayLike | None = None,
             hover: bool = False) -> bytes:
        """Frames to send this step; ``direction`` is v of Sec. 4.3.3 once searching, ``hover`` O > tau_OW."""
        c = self.config
        self.mav.receive(frames, t_us)
        if view is None or self.phase == Phase.PREFLIGHT:
            self.mav.attitude_setpoint(t_us, 0.0, 0.0, 0.0, 0.0, 0.0)
            if view is not None and self._handshake.advance():
                self.phase, self._t0_us = Phase.TAKEOFF, t_us
                self.pad = view.position.copy()
                self.yaw_ref = view.heading
            return self.mav.take_frames()
        self._estimate(view)
        rotation = rotation_from_quaternion(view.attitude_q)
        t = (t_us - self._t0_us) * 1e-6
        if self.phase == Phase.TAKEOFF and t >= c.takeoff_s:
            self.phase = Phase.SETTLE
        if self.phase == Phase.SETTLE and t >= c.takeoff_s + c.settle_s:
            self.phase, self.search_since_us = Phase.SEARCH, t_us
            self.search_start = view.position.copy()
            self.yaw_ref = zxy_euler(rotation)[2]   # gamma* = gamma_o
        if self.phase == Phase.SEARCH:
            self._search(t_us, view, rotation, np.zeros(3) if direction is None else direction, hover)
        else:
            self._hold(t_us, view, t)
        self.hte.command(self.last_thrust, float(rotation[2, 2]))
        return self.mav.take_frames()

    def _search(self, t_us: int, view: BodyView, rotation: np.ndarray, direction: ArrayLike, hover: bool) -> None:
        c = self.config
        cmd = mule_command(direction, view.velocity, rotation, self.yaw_ref, c.gains, c.gravity)
        self.last_command = cmd
        specific = cmd.specific_thrust
        z, vz = float(view.position[2]), float(view.velocity[2])
        if hover and c.hover_height_hold:
            if self.hover_height is None:
                self.hover_height = z
            specific = c.gravity + c.k_hover_p * (self.hover_height - z) - c.k_hover_d * vz
        else:
            self.hover_height = None
            if c.min_height_m is not None:
                floor = c.gravity + c.k_hover_p * (float(self.pad[2]) + c.min_height_m - z) - c.k_hover_d * vz
                self.floor_active = floor > specific
                specific = max(specific, floor)
        self.last_thrust = self.hte.normalised(specific)
        self.mav.rate_setpoint(t_us, *(float(w) for w in cmd.body_rate), self.last_thrust)

    def _hold(self, t_us: int, view: BodyView, t: float) -> None:
        """Takeoff climb and settle: PID on height, PD on x-y at the pad."""
        c = self.config
        p, v = view.position, view.velocity
        z_ref, vz_ref, az_ref = minimum_jerk(float(self.pad[2]), c.height_m, c.takeoff_s, t)
        error = z_ref - float(p[2])
        if p[2] > float(self.pad[2]) + 0.02:
            self._integral = min(max(self._integral + error * c.step_s, -1.0), 1.0)
        a_z = az_ref + c.k_d * (vz_ref - float(v[2])) + c.k_p * error + c.k_i * self._integral
        a_xy = c.k_hold_p * (self.pad[:2] - p[:2]) - c.k_hold_d * v[:2]
        inversion = CascadeGains(np.zeros(3), np.zeros(3), k_yaw=c.k_yaw, max_tilt=0.5)
        roll, pitch, thrust = invert_dynamics(np.array([a_xy[0], a_xy[1], a_z]), np.zeros(3), c.quad_mass,
                                              view.heading, c.gravity, inversion)
        self.last_thrust = self.hte.normalised(thrust / c.quad_mass)
        yaw_rate = -c.k_yaw * math.remainder(view.heading - self.yaw_ref, 2.0 * math.pi)
        self.mav.attitude_setpoint(t_us, roll, pitch, None, yaw_rate, self.last_thrust)
