"""Arming, flight modes, offboard semantics and the setpoint-loss failsafe (pure state).

Mirrors what PX4's commander does for the subset skyground simulates. All times are sim
microseconds passed in by the caller; nothing here reads a clock.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.frames import euler_zxy_from_quat, wrap_pi
from vehicles.mav.commands import AttitudeSetpoint, PositionTarget, RoverSetpoint
from vehicles.mav.config import HomeConfig
from vehicles.mav.navigator import Navigator
from vehicles.mav.params_protocol import ParamTable
from vehicles.mav.position_hold import (HoldGains, attitude_from_specific_force, heading_rate,
                                        quadrotor_track, rover_hold, rover_heading, velocity_setpoint)
from vehicles.mav.profile import VehicleProfile
from vehicles.mav.px4_modes import FlightMode, mode_name
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
WARNING = mavlink.MAV_SEVERITY_WARNING
CRITICAL = mavlink.MAV_SEVERITY_CRITICAL
INFO = mavlink.MAV_SEVERITY_INFO
TAKEOFF_ACCEPTANCE_M = 0.2


@dataclasses.dataclass
class _QuadSetpoint:
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = math.nan  # tracked heading when yaw_rate_radps is None
    yaw_rate_radps: float | None = 0.0
    thrust_normalized: float = 0.0
    body_rate: tuple[float, float, float] | None = None  # (p, q, r) FLU: rate mode


class Commander:
    """Vehicle state machine behind one MAVLink endpoint.

    Parameters
    ----------
    profile : VehicleProfile
        What kind of vehicle it commands (modes it may enter, whether it flies).
    params : ParamTable
        Live parameter table (COM_OF_LOSS_T, COM_OBL_RC_ACT, MPC_*, ... read on use).
    gravity_mps2 : float
        g, m/s^2.
    home : HomeConfig, optional
        Home (the ENU origin), where Return lands; mission items are placed about it.

    Attributes
    ----------
    mission : sequence of MissionItem
        The stored mission plan (the endpoint's MissionProtocol keeps it up to date).
    navigator : Navigator
        Mission and Return execution.
    """

    def __init__(self, profile: VehicleProfile, params: ParamTable, gravity_mps2: float = 9.81,
                 home: HomeConfig | None = None) -> None:
        self.profile = profile
        self.params = params
        self.gravity_mps2 = gravity_mps2
        self.armed = False
        self.mode = FlightMode.AUTO_LOITER
        self.failsafe = False
        self.events: list[tuple[int, str]] = []  # (MAV_SEVERITY, text) for STATUSTEXT
        self.snapshot: VehicleSnapshot | None = None
        self._quad = _QuadSetpoint()
        self._rover = RoverSetpoint(0.0, 0.0)
        self._last_setpoint_us: int | None = None
        self._hold: tuple[np.ndarray, float] | None = None
        self._takeoff_up_m = math.nan
        self._landed_since_us: int | None = None
        self._airborne = False
        self._position_target: PositionTarget | None = None
        self._nav_target = None
        self._vel_integral = np.zeros(3)  # m/s^2, ENU: velocity-loop integral (Mission, Return, position offboard)
        self._integral_t_us: int | None = None
        self.mission: list = []
        self.mission_current = 0
        self.navigator = Navigator(self._param, home or HomeConfig(0.0, 0.0, 0.0))
        # checks beyond the commander's own, each giving why it refuses or None: before arming,
        # and before a mission starts (with its items)
        self.arming_checks: list[Callable[[], str | None]] = []
        self.mission_checks: list[Callable[[list], str | None]] = []

    def _param(self, name: str, default: float) -> float:
        return self.params.get(name) if name in self.params else default

    def _setpoints_fresh(self, t_us: int) -> bool:
        loss_us = self._param("COM_OF_LOSS_T", 1.0) * 1e6
        return self._last_setpoint_us is not None and t_us - self._last_setpoint_us <= loss_us

    def _capture_hold(self) -> None:
        if self.snapshot is None:
            self._hold = None
            return
        yaw = euler_zxy_from_quat(self.snapshot.attitude_q)[2]
        self._hold = (np.array(self.snapshot.position_m, dtype=float), yaw)

    def _enter(self, mode: FlightMode) -> None:
        self.mode = mode
        self._vel_integral, self._integral_t_us = np.zeros(3), None
        if mode.holds_position:
            self._capture_hold()
        if self.snapshot is not None and self.armed:
            if mode is FlightMode.AUTO_MISSION:
                self.navigator.start_mission(self.mission, self.mission_current, self.snapshot)
            elif mode is FlightMode.AUTO_RTL:
                self.navigator.start_return(self.snapshot)

    # --- inputs -------------------------------------------------------------------
    def observe(self, t_us: int, snapshot: VehicleSnapshot) -> None:
        """Take the newest ground truth; runs takeoff completion and landing auto-disarm."""
        self.snapshot = snapshot
        if self._hold is None and self.mode.holds_position:
            self._capture_hold()
        if snapshot.landed:
            self._landed_since_us = t_us if self._landed_since_us is None else self._landed_since_us
        else:
            self._landed_since_us = None
            self._airborne = self._airborne or self.armed
        if self.mode is FlightMode.AUTO_TAKEOFF and self._hold is not None:
            if abs(snapshot.position_m[2] - self._hold[0][2]) < TAKEOFF_ACCEPTANCE_M:
                self.mode = FlightMode.AUTO_LOITER  # keeps the takeoff point as hold target
                self.events.append((INFO, "Takeoff complete, holding"))
        if self.mode in (FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL) and self.armed:
            self._nav_target = self.navigator.target(t_us, snapshot)
            self.events.extend(self.navigator.events)
            self.navigator.events.clear()
            self.mission_current = self.navigator.current if self.mode is FlightMode.AUTO_MISSION \
                else self.mission_current
        disarm_after = self._param("COM_DISARM_LAND", -1.0)
        if (self.armed and self._airborne and disarm_after > 0.0
                and self._landed_since_us is not None
                and t_us - self._landed_since_us >= disarm_after * 1e6):
            self.armed = False
            self.events.append((INFO, "Disarmed by landing"))
        self.tick(t_us)

    def tick(self, t_us: int) -> None:
        """Offboard setpoint-loss failsafe: no setpoint for COM_OF_LOSS_T sim seconds."""
        if self.mode is not FlightMode.OFFBOARD or self._setpoints_fresh(t_us):
            return
        self.failsafe = True
        action = int(self._param("COM_OBL_RC_ACT", 5))
        if action in (6, 7):
            self.armed = False
            self._enter(FlightMode.AUTO_LOITER)
        elif action == 4 and self.profile.multicopter:
            self._enter(FlightMode.AUTO_LAND)
        else:  # Position/Altitude/Manual need RC, absent in simulation: PX4 falls back to Hold
            self._enter(FlightMode.AUTO_LOITER)
        self.events.append((CRITICAL, f"Failsafe: offboard control lost, {mode_name(self.mode)}"
                            + (" and disarmed" if action in (6, 7) else "")))

    def accept_attitude(self, t_us: int, sp: AttitudeSetpoint) -> None:
        """Merge a validated SET_ATTITUDE_TARGET into the offboard setpoint."""
        q = self._quad
        self._position_target = None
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
        self._last_setpoint_us = t_us

    def accept_position(self, t_us: int, target: PositionTarget) -> None:
        """Take a validated position / velocity / acceleration setpoint (quadrotor offboard)."""
        if self._position_target is None:
            self._vel_integral, self._integral_t_us = np.zeros(3), None
        self._position_target = target
        self._last_setpoint_us = t_us

    def accept_rover(self, t_us: int, sp: RoverSetpoint) -> None:
        """Merge a validated rover setpoint into the offboard setpoint."""
        old = self._rover
        if sp.velocity_mps is not None:
            self._rover = sp
        else:
            self._rover = RoverSetpoint(
                old.forward_accel_mps2 if sp.forward_accel_mps2 is None else sp.forward_accel_mps2,
                old.turn_rate_radps if sp.turn_rate_radps is None else sp.turn_rate_radps)
        self._last_setpoint_us = t_us

    # --- commands (return MAV_RESULT) ------------------------------------------------
    def arm(self, t_us: int, arm: bool, force: bool) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM."""
        if arm:
            if self.armed:
                return ACCEPTED
            if self.mode is FlightMode.OFFBOARD and not self._setpoints_fresh(t_us) and not force:
                self.events.append((CRITICAL, "Arming denied: offboard signal lost"))
                return REJECTED
            denied = None if force else next(filter(None, (check() for check in self.arming_checks)), None)
            if denied is not None:
                self.events.append((CRITICAL, f"Arming denied: {denied}"))
                return REJECTED
            self.armed, self._airborne = True, False
            if self.mode.holds_position:
                self._capture_hold()
            if self.mode in (FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL):
                self._enter(self.mode)
            self.events.append((INFO, "Armed by external command"))
            return ACCEPTED
        if not self.armed:
            return ACCEPTED
        landed = self.snapshot is None or self.snapshot.landed
        if not landed and not force:
            self.events.append((CRITICAL, "Disarming denied: not landed"))
            return REJECTED
        self.armed = False
        self.events.append((INFO, "Disarmed by external command"))
        return ACCEPTED

    def set_mode(self, t_us: int, mode: FlightMode) -> int:
        """MAV_CMD_DO_SET_MODE / SET_MODE with a PX4 custom mode."""
        if mode not in self.profile.enterable_modes:
            self.events.append((CRITICAL, f"Switching to {mode_name(mode)} is currently not available"))
            return REJECTED
        if mode is FlightMode.OFFBOARD and not self._setpoints_fresh(t_us):
            self.events.append((CRITICAL, "Switching to Offboard is currently not available"))
            return REJECTED
        if mode is FlightMode.AUTO_TAKEOFF:
            return self.takeoff(t_us, math.nan)
        if mode is FlightMode.AUTO_MISSION and not self.mission:
            self.events.append((CRITICAL, "Mission rejected: no valid mission available"))
            return REJECTED
        if mode is FlightMode.AUTO_MISSION:
            denied = next(filter(None, (check(self.mission) for check in self.mission_checks)), None)
            if denied is not None:
                self.events.append((CRITICAL, denied))
                return REJECTED
        if mode is FlightMode.AUTO_RTL and not self.armed:
            self.events.append((CRITICAL, "Return denied: disarmed"))
            return REJECTED
        if mode is not self.mode:
            self._enter(mode)
        self.failsafe = False
        return ACCEPTED

    def takeoff(self, t_us: int, up_m: float) -> int:
        """MAV_CMD_NAV_TAKEOFF to ``up_m`` (ENU z, m; NaN: MIS_TAKEOFF_ALT above here)."""
        if not self.profile.multicopter:
            return UNSUPPORTED
        if not self.armed or self.snapshot is None:
            self.events.append((CRITICAL, "Takeoff denied: disarm or no state"))
            return REJECTED
        z = float(self.snapshot.position_m[2])
        minimum = self._param("MIS_TAKEOFF_ALT", 2.5)
        target = z + minimum if math.isnan(up_m) else up_m
        if target < minimum:  # PX4 navigator: a takeoff below the minimum is raised to it
            self.events.append((INFO, f"Using minimum takeoff altitude: {minimum:.2f} m"))
            target = minimum
        if not target > z + TAKEOFF_ACCEPTANCE_M:
            self.events.append((WARNING, "Takeoff denied: altitude below vehicle"))
            return DENIED
        self._enter(FlightMode.AUTO_TAKEOFF)
        position, yaw = self._hold
        position[2] = target
        self.failsafe = False
        return ACCEPTED

    def reposition(self, t_us: int, position_m: np.ndarray, yaw_rad: float) -> int:
        """MAV_CMD_DO_REPOSITION: Hold at ``position_m`` (ENU; NaN entries: keep), ``yaw_rad``."""
        if not self.profile.multicopter:
            return UNSUPPORTED
        if not self.armed or self.snapshot is None:
            self.events.append((CRITICAL, "Reposition denied: disarmed"))
            return REJECTED
        self._enter(FlightMode.AUTO_LOITER)
        here = np.array(self.snapshot.position_m, dtype=float)
        target = np.where(np.isfinite(position_m), position_m, here)
        yaw = yaw_rad if math.isfinite(yaw_rad) else self._hold[1]
        offset = target[:2] - here[:2]
        if not math.isfinite(yaw_rad) and int(self._param("MPC_YAW_MODE", 0)) in (0, 3, 4) \
                and math.hypot(*offset) > self._param("NAV_ACC_RAD", 2.0):
            yaw = math.atan2(offset[1], offset[0])  # PX4 FlightTaskAuto: face where it goes
        self._hold = (target, yaw)
        self.failsafe = False
        return ACCEPTED

    def land(self, t_us: int) -> int:
        """MAV_CMD_NAV_LAND at the current horizontal position."""
        return self.set_mode(t_us, FlightMode.AUTO_LAND) if self.profile.multicopter else UNSUPPORTED

    # --- outputs ----------------------------------------------------------------------
    def landed_state(self) -> int:
        """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""
        if self.snapshot is None or self.snapshot.landed:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self.mode is FlightMode.AUTO_TAKEOFF:
            return mavlink.MAV_LANDED_STATE_TAKEOFF
        if self.mode is FlightMode.AUTO_LAND:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    def command(self, t_us: int) -> VehicleCommand:
        """The command the physics should track at ``t_us`` (see docs/mavlink.md)."""
        self.tick(t_us)
        base = dict(armed=self.armed, mode=self.mode, failsafe=self.failsafe)
        if not self.armed:
            return VehicleCommand(**base)
        snap = self.snapshot
        if not self.profile.multicopter:
            if self.mode is FlightMode.OFFBOARD:
                if self._rover.velocity_mps is not None and snap is not None:
                    return VehicleCommand(**base, **self._rover_velocity(snap, self._rover.velocity_mps))
                return VehicleCommand(**base, forward_accel_mps2=self._rover.forward_accel_mps2,
                                      turn_rate_radps=self._rover.turn_rate_radps)
            if snap is None:
                return VehicleCommand(**base)
            accel, turn = rover_hold(snap, self._param("GND_SPEED_P", 2.0),
                                     self._param("GND_MAX_ACC", 1.0))
            return VehicleCommand(**base, forward_accel_mps2=accel, turn_rate_radps=turn,
                                  yaw_rad=rover_heading(snap))
        if self.mode is FlightMode.OFFBOARD and self._position_target is not None:
            return self._track_position_target(t_us, base, snap)
        if self.mode in (FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL):
            return self._track_navigator(t_us, base, snap)
        if self.mode is FlightMode.OFFBOARD:
            q = self._quad
            if q.body_rate is not None:
                # roll and pitch echo the current attitude (ATTITUDE_TARGET), the FCU ignores them
                roll, pitch, yaw = (0.0, 0.0, math.nan) if snap is None else euler_zxy_from_quat(snap.attitude_q)
                return VehicleCommand(**base, roll_rad=roll, pitch_rad=pitch, yaw_rate_radps=q.body_rate[2],
                                      thrust_normalized=q.thrust_normalized, yaw_rad=yaw,
                                      body_rate_radps=q.body_rate)
            rate = q.yaw_rate_radps
            if rate is None:
                yaw = 0.0 if snap is None else euler_zxy_from_quat(snap.attitude_q)[2]
                rate = heading_rate(q.yaw_rad, yaw, self._param("MC_YAW_P", 2.8),
                                    math.radians(self._param("MC_YAWRATE_MAX", 200.0)))
            return VehicleCommand(**base, roll_rad=q.roll_rad, pitch_rad=q.pitch_rad,
                                  yaw_rate_radps=rate, thrust_normalized=q.thrust_normalized,
                                  yaw_rad=q.yaw_rad)
        if snap is None or self._hold is None:
            return VehicleCommand(**base)
        position, yaw_ref = self._hold
        velocity = np.zeros(3)
        if self.mode is FlightMode.AUTO_LAND:
            position = np.array([position[0], position[1], snap.position_m[2]])
            velocity[2] = -self._param("MPC_LAND_SPEED", 0.7)
        if snap.landed and (self.mode is FlightMode.AUTO_LAND
                            or position[2] <= snap.position_m[2] + TAKEOFF_ACCEPTANCE_M):
            return VehicleCommand(**base, yaw_rad=yaw_ref)  # on the ground: idle
        roll, pitch, rate, thrust = quadrotor_track(snap, position, velocity, yaw_ref,
                                                    self.hold_gains())
        return VehicleCommand(**base, roll_rad=roll, pitch_rad=pitch, yaw_rate_radps=rate,
                              thrust_normalized=thrust, yaw_rad=yaw_ref)

    def _rover_velocity(self, snap: VehicleSnapshot, velocity: tuple[float, float]) -> dict:
        """Unicycle (3.3) inputs tracking a ground velocity: heading along it, speed held."""
        psi = rover_heading(snap)
        speed_ref = math.hypot(*velocity)
        turn_max = math.radians(self._param("GND_MAX_YAWRATE", 180.0))
        turn = 0.0
        if speed_ref > 0.05:
            turn = heading_rate(math.atan2(velocity[1], velocity[0]), psi, self._param("GND_YAW_P", 2.0),
                                turn_max)
            speed_ref *= max(0.0, math.cos(wrap_pi(math.atan2(velocity[1], velocity[0]) - psi)))
        speed = snap.velocity_mps[0] * math.cos(psi) + snap.velocity_mps[1] * math.sin(psi)
        accel_max = self._param("GND_MAX_ACC", 1.0)
        accel = float(np.clip(self._param("GND_SPEED_P", 2.0) * (speed_ref - speed), -accel_max, accel_max))
        return {"forward_accel_mps2": accel, "turn_rate_radps": turn}

    def _velocity_integral(self, t_us: int, snap: VehicleSnapshot, position: np.ndarray,
                           velocity: np.ndarray, gains: HoldGains) -> np.ndarray:
        """PX4's velocity-loop integral (MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC), once per sim time.

        Integrated on the first call at a new ``t_us`` only (the command is also asked for
        telemetry), not while landed; bounded to 3 m/s^2 per axis against wind-up.
        """
        last, self._integral_t_us = self._integral_t_us, t_us
        if last is None or t_us <= last or snap.landed:
            if last is not None and t_us < last:
                self._integral_t_us = last
            return self._vel_integral
        dt = min(t_us - last, 100_000) * 1e-6
        dv = velocity_setpoint(snap, position, velocity, gains) - snap.velocity_mps
        k = np.array([self._param("MPC_XY_VEL_I_ACC", 0.4)] * 2 + [self._param("MPC_Z_VEL_I_ACC", 2.0)])
        self._vel_integral = np.clip(self._vel_integral + k * dv * dt, -3.0, 3.0)
        return self._vel_integral

    def _track_navigator(self, t_us: int, base: dict, snap: VehicleSnapshot | None) -> VehicleCommand:
        nav = self._nav_target
        if snap is None or nav is None:
            return VehicleCommand(**base)
        position, velocity = nav.position_m.copy(), nav.velocity_mps.copy()  # the leg profile's feed-forward
        if nav.landing:
            position[2] = snap.position_m[2]
            velocity[2] = -self._param("MPC_LAND_SPEED", 0.7)
            if snap.landed:
                return VehicleCommand(**base, yaw_rad=nav.yaw_rad)
        elif snap.landed and position[2] <= snap.position_m[2] + TAKEOFF_ACCEPTANCE_M:
            return VehicleCommand(**base, yaw_rad=nav.yaw_rad)
        gains = dataclasses.replace(self.hold_gains(), xy_vel_max=nav.cruise_mps)
        integral = self._velocity_integral(t_us, snap, position, velocity, gains)
        roll, pitch, rate, thrust = quadrotor_track(snap, position, velocity, nav.yaw_rad, gains,
                                                    accel_ref_mps2=integral)
        return VehicleCommand(**base, roll_rad=roll, pitch_rad=pitch, yaw_rate_radps=rate,
                              thrust_normalized=thrust, yaw_rad=nav.yaw_rad)

    def _track_position_target(self, t_us: int, base: dict, snap: VehicleSnapshot | None) -> VehicleCommand:
        sp = self._position_target
        if snap is None:
            return VehicleCommand(**base)
        yaw_now = euler_zxy_from_quat(snap.attitude_q)[2]
        gains = self.hold_gains()
        if sp.yaw_rad is not None:
            yaw_ref, rate = sp.yaw_rad, None
        else:
            yaw_ref, rate = yaw_now, (sp.yaw_rate_radps or 0.0)
        if sp.acceleration_only:
            f = sp.acceleration_mps2 + np.array([0.0, 0.0, self.gravity_mps2])
            roll, pitch, norm = attitude_from_specific_force(f, yaw_now, gains.tilt_max_rad)
            thrust = float(np.clip(norm / self.gravity_mps2 * gains.thrust_hover, 0.0, 1.0))
            rate_cmd = heading_rate(yaw_ref, yaw_now, gains.yaw_p, gains.yaw_rate_max_radps)
        else:
            # an axis without a position setpoint is velocity-controlled: no position error
            position = np.where(np.isnan(sp.position_m), snap.position_m, sp.position_m)
            velocity = np.nan_to_num(sp.velocity_mps, nan=0.0)
            accel = np.nan_to_num(sp.acceleration_mps2, nan=0.0)
            accel = accel + self._velocity_integral(t_us, snap, position, velocity, gains)
            roll, pitch, rate_cmd, thrust = quadrotor_track(snap, position, velocity, yaw_ref, gains,
                                                            accel_ref_mps2=accel)
        if rate is not None:
            rate_cmd = float(np.clip(rate, -gains.yaw_rate_max_radps, gains.yaw_rate_max_radps))
        return VehicleCommand(**base, roll_rad=roll, pitch_rad=pitch, yaw_rate_radps=rate_cmd,
                              thrust_normalized=thrust, yaw_rad=yaw_ref)

    def hold_gains(self) -> HoldGains:
        """HoldGains from the live MPC_*/MC_* parameters."""
        p = self._param
        return HoldGains(
            xy_p=p("MPC_XY_P", 0.95), z_p=p("MPC_Z_P", 1.0), xy_vel_p=p("MPC_XY_VEL_P_ACC", 1.8),
            z_vel_p=p("MPC_Z_VEL_P_ACC", 4.0), thrust_hover=p("MPC_THR_HOVER", 0.5),
            xy_vel_max=p("MPC_XY_CRUISE", 12.0), z_vel_max_up=p("MPC_Z_VEL_MAX_UP", 3.0),
            z_vel_max_down=p("MPC_Z_VEL_MAX_DN", 1.5),
            tilt_max_rad=math.radians(p("MPC_TILTMAX_AIR", 45.0)), yaw_p=p("MC_YAW_P", 2.8),
            yaw_rate_max_radps=math.radians(p("MC_YAWRATE_MAX", 200.0)),
            gravity_mps2=self.gravity_mps2)
