"""Flying a quadrotor through MAVLink by desired acceleration: arm, climb, hold, fly.

:class:`OffboardFlight` is the flight every mission of this project shares. Phases:

``PREFLIGHT``  idle attitude setpoints (PX4 needs a stream before OFFBOARD), arm, then
               OFFBOARD (:class:`mission.kit.link.OffboardLink`), each to its COMMAND_ACK;
``TAKEOFF``    minimum-jerk climb (2.30) from where the vehicle stood (the pad) to
               ``height_m``, x-y held at the pad (:mod:`mission.kit.holds`);
``FLYING``     from the first pose within ``height_tolerance_m`` below the height: the
               caller's horizontal acceleration, the height held;
``LANDING``    after :meth:`OffboardFlight.land`: the vehicle's own AUTO_LAND (NAV_LAND),
               no setpoints; :attr:`OffboardFlight.landed` once it disarmed on the ground.

The acceleration, vertical hold included, becomes roll, pitch and thrust by dynamic
inversion (2.46)-(2.50) (:mod:`mission.kit.inversion`), sent as SET_ATTITUDE_TARGET with a
yaw-rate hold on the reference heading (0, east, or the pad's heading). A mission with its
own controller after the climb subclasses it and overrides :meth:`OffboardFlight.fly`
(the data mule does). No zenoh and no clock: the caller hands in each step's frames,
time and mocap view, and publishes what :meth:`OffboardFlight.step` returns on ``in_key``;
bound to a participant context, :meth:`OffboardFlight.pump` does both.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bridge.geometry import wrap_pi
from bridge.inbox import Inbox
from bridge.participant import ParticipantContext
from mission.kit.bodies import BodyView
from mission.kit.holds import AltitudeGains, AltitudeHold, position_hold
from mission.kit.inversion import InversionLimits, invert_dynamics
from mission.kit.link import MISSION_SYSID, OffboardLink
from mission.kit.minimum_jerk import minimum_jerk
from vehicles.params import load_quadrotor_params


class Phase(enum.IntEnum):
    PREFLIGHT = 0
    TAKEOFF = 1
    FLYING = 2
    LANDING = 3


@dataclass(frozen=True)
class FlightConfig:
    """How a quadrotor is flown by :class:`OffboardFlight`.

    Attributes
    ----------
    height_m : float
        Flight height (end of the climb), m.
    max_total_thrust_n : float
        Thrust of normalized command 1, N (the vehicle's 4 f_max).
    quad_mass : float
        m_q for the inversion (2.50), kg (Table 4.4).
    takeoff_s : float
        Duration of the minimum-jerk climb, s.
    height_tolerance_m : float
        FLYING from the first pose at or above height_m minus this, m.
    altitude : AltitudeGains
        The altitude hold (:class:`mission.kit.holds.AltitudeHold`).
    k_hold_p, k_hold_v : float
        Horizontal position hold during the climb, 1/s^2 and 1/s.
    k_yaw : float
        Yaw hold, 1/s: yaw rate -k_yaw (psi - psi_ref).
    hold_pad_heading : bool
        psi_ref is the heading the vehicle had on the pad (False: 0, east).
    limits : InversionLimits
        Tilt and vertical-force limits of the inversion.
    max_horizontal_accel : float or None
        Clamp on the norm of the horizontal acceleration, m/s^2 (None: none).
    drag_n_s_per_m : float or None
        Horizontal linear (rotor) drag the inversion compensates, N s/m: the commanded
        force gets + drag v_xy, so the flown vehicle is a double integrator (0: (2.50) as
        printed; None: no compensation term at all).
    gravity : float
    step_s : float
        The bus step, s (the integral's sample time).
    """

    height_m: float
    max_total_thrust_n: float
    quad_mass: float = 0.531
    takeoff_s: float = 3.0
    height_tolerance_m: float = 0.05
    altitude: AltitudeGains = field(default_factory=AltitudeGains)
    k_hold_p: float = 4.0
    k_hold_v: float = 4.0
    k_yaw: float = 1.0
    hold_pad_heading: bool = False
    limits: InversionLimits = field(default_factory=InversionLimits)
    max_horizontal_accel: float | None = 3.0
    drag_n_s_per_m: float | None = 0.0
    gravity: float = 9.81
    step_s: float = 0.01

    @classmethod
    def of_quadrotor(cls, height_m: float, step_s: float, **options) -> FlightConfig:
        """The configuration for the bundled quadrotor (``vehicles.params``): its thrust of
        command 1, mass and gravity; ``options`` are any other field."""
        quad = load_quadrotor_params()
        return cls(height_m, quad.max_total_thrust_n, quad.mass_kg, gravity=quad.gravity_m_s2, step_s=step_s,
                   **options)


class OffboardFlight:
    """A quadrotor flown by desired acceleration (module docstring).

    Parameters
    ----------
    target_system : int
        MAVLink system id of the quadrotor.
    config : FlightConfig
    system_id : int
        The mission's own MAVLink system id.
    context : ParticipantContext, optional
        The participant publishing the frames (for :meth:`pump`).
    """

    phases: type[enum.IntEnum] = Phase  # a subclass's own phases begin PREFLIGHT, TAKEOFF and have LANDING

    def __init__(self, target_system: int, config: FlightConfig, system_id: int = MISSION_SYSID,
                 context: ParticipantContext | None = None) -> None:
        self.config = config
        self.link = OffboardLink(target_system, context, system_id=system_id)
        self.mav = self.link.mav
        self.in_key, self.out_key = self.link.in_key, self.link.out_key
        self.phase = self.phases.PREFLIGHT
        self.takeoff_t0_us = 0
        self.pad: NDArray[np.float64] | None = None
        self.yaw_ref = 0.0
        self.altitude: AltitudeHold | None = None
        self.flying_since_us: int | None = None
        self.last_accel = np.zeros(3)
        self.last_thrust = 0.0

    @property
    def flying(self) -> bool:
        return self.phase is Phase.FLYING

    @property
    def landed(self) -> bool:
        """Whether the vehicle landed (and disarmed) after :meth:`land`."""
        return self.phase is self.phases.LANDING and self.mav.heartbeat is not None and not self.mav.armed

    @property
    def refused(self) -> list[str]:
        return self.link.refused

    @property
    def publishes(self) -> tuple[str, ...]:
        return self.link.publishes

    @property
    def subscribes(self) -> dict:
        return self.link.subscribes

    def land(self) -> None:
        """Hand the vehicle to its AUTO_LAND where it is (once; later calls do nothing)."""
        if self.phase is not self.phases.LANDING:
            self.phase = self.phases.LANDING
            self.mav.land()

    def pump(self, t_us: int, inbox: Inbox, view: BodyView | None, *command) -> None:
        """:meth:`step` on the bus: the frames from ``inbox``, the answer published (needs a context)."""
        self.link.send(self.step(t_us, inbox.payload(self.out_key), view, *command))

    def step(self, t_us: int, frames: bytes, view: BodyView | None, *command) -> bytes:
        """Frames to send this step; ``command`` goes to :meth:`fly` once the climb began."""
        self.link.receive(frames, t_us)
        if self.phase is self.phases.LANDING:
            return self.link.take_frames()
        if view is None or self.phase == self.phases.PREFLIGHT:
            self.mav.attitude_setpoint(t_us, 0.0, 0.0, 0.0, 0.0, 0.0)
            if view is not None and self.link.advance():
                self.phase, self.takeoff_t0_us = self.phases.TAKEOFF, t_us
                self.pad = view.position.copy()
                self.yaw_ref = view.heading if self.config.hold_pad_heading else 0.0
                self.altitude = AltitudeHold(self.config.altitude, self.config.step_s, float(self.pad[2]))
            return self.link.take_frames()
        self.fly(t_us, view, *command)
        return self.link.take_frames()

    def fly(self, t_us: int, view: BodyView, horizontal_accel: ArrayLike | None = None) -> None:
        """Climb; FLYING from the first pose near the height, then ``horizontal_accel``.

        ``horizontal_accel`` (m/s^2, x-y, shape (2,) or (3,) whose z is ignored) acts once
        FLYING; before, the vehicle holds where it stood.
        """
        c = self.config
        if self.phase == Phase.TAKEOFF and view.position[2] >= c.height_m - c.height_tolerance_m:
            self.phase, self.flying_since_us = Phase.FLYING, t_us
        self.hold(t_us, view, horizontal_accel if self.phase == Phase.FLYING else None)

    def hold(self, t_us: int, view: BodyView, horizontal_accel: ArrayLike | None = None) -> None:
        """Send the setpoint of the climb to the height and its hold (x-y: pad or ``horizontal_accel``)."""
        c = self.config
        p, v = view.position, view.velocity
        t = (t_us - self.takeoff_t0_us) * 1e-6
        z_ref, vz_ref, az_ref = minimum_jerk(float(self.pad[2]), c.height_m, c.takeoff_s, t)
        if horizontal_accel is not None:
            a_xy = np.asarray(horizontal_accel, float)[:2]
        else:
            a_xy = position_hold(self.pad[:2], p[:2], v[:2], c.k_hold_p, c.k_hold_v)
        if c.drag_n_s_per_m is not None:
            a_xy = a_xy + (c.drag_n_s_per_m / c.quad_mass) * v[:2]
        if c.max_horizontal_accel is not None:
            norm = math.hypot(*a_xy)
            if norm > c.max_horizontal_accel:
                a_xy = a_xy * (c.max_horizontal_accel / norm)
        a_z = self.altitude(z_ref, vz_ref, az_ref, float(p[2]), float(v[2]))
        accel = np.array([a_xy[0], a_xy[1], a_z])
        yaw = view.heading
        roll, pitch, thrust = invert_dynamics(accel, np.zeros(3), c.quad_mass, yaw, c.gravity, c.limits)
        self.last_accel = accel
        self.last_thrust = self.normalised_thrust(thrust)
        yaw_rate = -c.k_yaw * wrap_pi(yaw - self.yaw_ref)
        self.mav.attitude_setpoint(t_us, roll, pitch, None, yaw_rate, self.last_thrust)

    def normalised_thrust(self, thrust_n: float) -> float:
        """The normalized thrust command [0, 1] of a collective thrust, N."""
        return min(max(thrust_n / self.config.max_total_thrust_n, 0.0), 1.0)


def at_height(view: BodyView | None, height_m: float, tolerance_m: float = 0.05) -> bool:
    """Whether the pose ``view`` is within ``tolerance_m`` below ``height_m`` (or above it)."""
    return view is not None and float(view.position[2]) >= height_m - tolerance_m
