"""Flying the data mule through MAVLink: :class:`mission.kit.flight.OffboardFlight` with a search.

Phases (bus time):

``PREFLIGHT``  idle setpoints, arm, OFFBOARD (each to its COMMAND_ACK).
``TAKEOFF``    minimum-jerk climb from the pad to the start height, x-y held at the pad;
               altitude PID + dynamic inversion (2.49)-(2.50) sent as attitude/thrust
               (the kit's climb and hold, heading held at the pad's).
``SETTLE``     hold the start position, so the search starts from rest and the
               hover-thrust estimate has converged.
``SEARCH``     the dissertation's controller (4.39)-(4.42) for the desired direction the
               caller hands in (mu or zero, Sec. 4.3.3), sent as body-rate/thrust setpoints
               (PX4 offboard rate mode; :mod:`mission.datamule.mule_control`).
``RETURN``     after :meth:`MuleFlight.fly_to` (the data is on board): a minimum-jerk path
               (2.30) from where the mule is to the delivery point, tracked with PID
               (:class:`mission.datamule.staging.Staging`) and flown by dynamic inversion
               (2.50) as attitude/thrust setpoints;
``DELIVER``    from the first step the mule is still at the point: hold it (the same tracker);
``LANDING``    after :meth:`OffboardFlight.land`: the vehicle's own AUTO_LAND.

Hover (v = 0 while O > tau_OW): (4.39)-(4.41) as printed (a = -r_dot); with
``hover_height_hold`` the vertical term of (4.42) is a height hold at the height where
the hover began, F / m_q = g + k_hover_p (z_h - z) - k_hover_d z_dot, instead of
g + k_v a_z: with k_v = 0.01 (a 100 s time constant) a mule that passes tau_OW while
descending keeps descending onto the sensor (decision 7 of docs/datamule.md, Part B).

Ground clearance (not in the text, whose simulations have no ground): while searching,
the specific thrust is at least that of a height floor at ``min_height_m`` above the pad,
g + k_hover_p (h_min - z) - k_hover_d z_dot; above the floor, descending slowly, (4.42)
alone acts (decision 8). A ceiling (``max_height_m``, none by default) is the same bound
from above, for a room: the specific thrust is at most that of a height hold at h_max.

The takeoff and settle are not in the text (its simulations start in the air at rest);
they stand for getting there. t = 0 of Sec. 4.3.4 is the start of ``SEARCH``.

:class:`MuleFlight` is a subclass, not a configuration, of the kit's flight: after the climb
it flies its own controller, (4.39)-(4.42) through body-rate setpoints with the thrust
normalised by a hover-thrust estimate, where the kit's flight takes a horizontal acceleration.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from bridge.geometry import euler_zxy_from_rotation, rotation_from_quaternion, wrap_pi
from mission.datamule.mule_control import HoverThrustEstimator, MuleCommand, MuleGains, mule_command
from mission.datamule.staging import Staging, StagingConfig
from mission.kit.bodies import BodyView
from mission.kit.flight import FlightConfig as KitFlightConfig
from mission.kit.flight import OffboardFlight
from mission.kit.holds import AltitudeGains
from mission.kit.inversion import InversionLimits, invert_dynamics
from mission.kit.link import MISSION_SYSID


class Phase(enum.IntEnum):
    PREFLIGHT = 0
    TAKEOFF = 1
    SETTLE = 2
    SEARCH = 3
    RETURN = 4
    DELIVER = 5
    LANDING = 6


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
    max_height_m : float or None
        Ceiling above the pad while searching, m (None: none).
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
    max_height_m: float | None = None
    step_s: float = 0.01
    gravity: float = 9.81

    def climb(self) -> KitFlightConfig:
        """The kit's flight of the takeoff and settle (integral clamped at 1 m s, tilt at 0.5 rad)."""
        return KitFlightConfig(
            self.height_m, self.max_total_thrust_n, self.quad_mass, self.takeoff_s,
            altitude=AltitudeGains(self.k_p, self.k_d, self.k_i, integral_bound=1.0),
            k_hold_p=self.k_hold_p, k_hold_v=self.k_hold_d, k_yaw=self.k_yaw, hold_pad_heading=True,
            limits=InversionLimits(max_tilt=0.5), max_horizontal_accel=None, drag_n_s_per_m=None,
            gravity=self.gravity, step_s=self.step_s)


class MuleFlight(OffboardFlight):
    """The mule's MAVLink side (module docstring). No zenoh, no clock: frames in, frames out."""

    phases = Phase

    def __init__(self, target_system: int, config: FlightConfig, system_id: int = MISSION_SYSID) -> None:
        super().__init__(target_system, config.climb(), system_id)
        self.mule_config = c = config
        k0 = c.max_total_thrust_n / c.quad_mass  # nominal thrust map: m/s^2 per unit command
        self.hte = HoverThrustEstimator(k0, c.hte_tau_s, c.step_s, c.hte_delay_steps, c.gravity)
        self.search_since_us: int | None = None
        self.search_start: np.ndarray | None = None
        self._last_vz: float | None = None
        self.last_command: MuleCommand | None = None
        self.hover_height: float | None = None
        self.floor_active = False
        self.path: Staging | None = None
        self.return_since_us: int | None = None
        self.arrived_us: int | None = None

    def fly_to(self, target: ArrayLike, speed_m_s: float, t_us: int) -> None:
        """Leave the search for ``target`` (m, ENU): RETURN along a minimum-jerk path at
        ``speed_m_s`` mean (at least 3 s), then DELIVER there (module docstring)."""
        self.path = Staging(np.asarray(target, float), StagingConfig(speed_m_s=speed_m_s))
        self.phase, self.return_since_us = Phase.RETURN, t_us

    def normalised_thrust(self, thrust_n: float) -> float:
        """The command of ``thrust_n`` through the hover-thrust estimate."""
        return self.hte.normalised(thrust_n / self.mule_config.quad_mass)

    def _estimate(self, view: BodyView) -> None:
        """Feed the hover-thrust estimate one airborne acceleration sample."""
        vz = float(view.velocity[2])
        if self._last_vz is not None and self.pad is not None and view.position[2] > self.pad[2] + 0.1:
            self.hte.update((vz - self._last_vz) / self.mule_config.step_s, self.mule_config.gravity)
        self._last_vz = vz

    def fly(self, t_us: int, view: BodyView, direction: ArrayLike | None = None, hover: bool = False) -> None:
        """``direction`` is v of Sec. 4.3.3 once searching, ``hover`` O > tau_OW."""
        c = self.mule_config
        self._estimate(view)
        rotation = rotation_from_quaternion(view.attitude_q)
        t = (t_us - self.takeoff_t0_us) * 1e-6
        if self.phase == Phase.TAKEOFF and t >= c.takeoff_s:
            self.phase = Phase.SETTLE
        if self.phase == Phase.SETTLE and t >= c.takeoff_s + c.settle_s:
            self.phase, self.search_since_us = Phase.SEARCH, t_us
            self.search_start = view.position.copy()
            self.yaw_ref = euler_zxy_from_rotation(rotation)[2]   # gamma* = gamma_o
        if self.phase == Phase.SEARCH:
            self._search(t_us, view, rotation, np.zeros(3) if direction is None else direction, hover)
        elif self.phase in (Phase.RETURN, Phase.DELIVER):
            self._follow_path(t_us, view)
        else:
            self.hold(t_us, view)
        self.hte.command(self.last_thrust, float(rotation[2, 2]))

    def _search(self, t_us: int, view: BodyView, rotation: np.ndarray, direction: ArrayLike, hover: bool) -> None:
        c = self.mule_config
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
            if c.max_height_m is not None:
                ceiling = c.gravity + c.k_hover_p * (float(self.pad[2]) + c.max_height_m - z) - c.k_hover_d * vz
                specific = min(specific, ceiling)
        self.last_thrust = self.hte.normalised(specific)
        self.mav.rate_setpoint(t_us, *(float(w) for w in cmd.body_rate), self.last_thrust)

    def _follow_path(self, t_us: int, view: BodyView) -> None:
        """RETURN and DELIVER: the path's acceleration through (2.50), heading held."""
        c, kit = self.mule_config, self.config
        accel = self.path.command(t_us, view.position, view.velocity)
        if self.phase == Phase.RETURN and self.path.done_us is not None:
            self.phase, self.arrived_us = Phase.DELIVER, t_us
        roll, pitch, thrust = invert_dynamics(accel, np.zeros(3), c.quad_mass, view.heading, c.gravity, kit.limits)
        self.last_accel = accel
        self.last_thrust = self.normalised_thrust(thrust)
        yaw_rate = -kit.k_yaw * wrap_pi(view.heading - self.yaw_ref)
        self.mav.attitude_setpoint(t_us, roll, pitch, None, yaw_rate, self.last_thrust)
