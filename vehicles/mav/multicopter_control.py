"""The multicopter's own controller: tracks whichever setpoint its control mode selects (pure).

As PX4's multicopter position controller and its flight tasks, it takes the commander's
:class:`~vehicles.mav.control_mode.ControlMode` and flies the reference that mode selects:
the offboard position, velocity or acceleration setpoint (with PX4's velocity integral),
the offboard attitude or body-rate setpoint (passed to the FCU), the navigator's Mission
or Return reference (leg profile feed-forward, velocity integral), or the hold target of
Hold, Position, Takeoff and Land (P cascade only). The loops themselves are
:mod:`vehicles.mav.position_hold`'s (2.50)-(2.51); gains are read from the live MPC_*/MC_*
parameters on every command.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from bridge.geometry import euler_zxy_from_quaternion
from vehicles.mav.commands import PositionTarget
from vehicles.mav.control_mode import TAKEOFF_ACCEPTANCE_M, ControlMode, HoldTarget, NavTarget, Setpoints
from vehicles.mav.offboard import AttitudeTarget
from vehicles.mav.position_hold import (HoldGains, attitude_from_specific_force, heading_rate,
                                        quadrotor_track, velocity_setpoint)
from vehicles.mav.px4_modes import FlightMode
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

INTEGRAL_LIMIT_MPS2 = 3.0  # velocity integral bound per axis, against wind-up
MAX_INTEGRAL_STEP_US = 100_000


class MulticopterController:
    """Position, attitude and hold control of one multicopter.

    Parameters
    ----------
    param : callable
        ``param(name, default)`` reading the live parameter table.
    gravity_mps2 : float
        g, m/s^2.
    """

    def __init__(self, param: Callable[[str, float], float], gravity_mps2: float = 9.81) -> None:
        self._param = param
        self.gravity_mps2 = gravity_mps2
        self._vel_integral = np.zeros(3)  # m/s^2, ENU: velocity-loop integral (Mission, Return, position offboard)
        self._integral_t_us: int | None = None
        self._epoch: tuple[int, int] | None = None  # (mode entry, position-setpoint start) it integrated for

    def command(self, t_us: int, control: ControlMode, setpoints: Setpoints,
                snapshot: VehicleSnapshot | None) -> VehicleCommand:
        """The FCU command (roll, pitch, yaw rate, thrust) at ``t_us``."""
        epoch = (control.entry, setpoints.offboard.position_starts)
        if epoch != self._epoch:  # a new mode or a new position setpoint stream: restart the integral
            self._epoch = epoch
            self._vel_integral, self._integral_t_us = np.zeros(3), None
        base = dict(armed=control.armed, mode=control.mode, failsafe=control.failsafe)
        if not control.armed:
            return VehicleCommand(**base)
        if control.offboard and setpoints.offboard.position is not None:
            return self._track_position_target(t_us, base, setpoints.offboard.position, snapshot)
        if control.navigated:
            return self._track_navigator(t_us, base, setpoints.navigator, snapshot)
        if control.offboard:
            return self._attitude(base, setpoints.offboard.attitude, snapshot)
        return self._hold(base, control.mode, setpoints.hold, snapshot)

    def _attitude(self, base: dict, q: AttitudeTarget, snap: VehicleSnapshot | None) -> VehicleCommand:
        if q.body_rate is not None:
            # roll and pitch echo the current attitude (ATTITUDE_TARGET), the FCU ignores them
            roll, pitch, yaw = (0.0, 0.0, math.nan) if snap is None else euler_zxy_from_quaternion(snap.attitude_q)
            return VehicleCommand(**base, roll_rad=roll, pitch_rad=pitch, yaw_rate_radps=q.body_rate[2],
                                  thrust_normalized=q.thrust_normalized, yaw_rad=yaw,
                                  body_rate_radps=q.body_rate)
        rate = q.yaw_rate_radps
        if rate is None:
            yaw = 0.0 if snap is None else euler_zxy_from_quaternion(snap.attitude_q)[2]
            rate = heading_rate(q.yaw_rad, yaw, self._param("MC_YAW_P", 2.8),
                                math.radians(self._param("MC_YAWRATE_MAX", 200.0)))
        return VehicleCommand(**base, roll_rad=q.roll_rad, pitch_rad=q.pitch_rad,
                              yaw_rate_radps=rate, thrust_normalized=q.thrust_normalized,
                              yaw_rad=q.yaw_rad)

    def _hold(self, base: dict, mode: FlightMode, hold: HoldTarget | None,
              snap: VehicleSnapshot | None) -> VehicleCommand:
        if snap is None or hold is None:
            return VehicleCommand(**base)
        position, yaw_ref = hold.position_m, hold.yaw_rad
        velocity = np.zeros(3)
        if mode is FlightMode.AUTO_LAND:
            position = np.array([position[0], position[1], snap.position_m[2]])
            velocity[2] = -self._param("MPC_LAND_SPEED", 0.7)
        if snap.landed and (mode is FlightMode.AUTO_LAND
                            or position[2] <= snap.position_m[2] + TAKEOFF_ACCEPTANCE_M):
            return VehicleCommand(**base, yaw_rad=yaw_ref)  # on the ground: idle
        roll, pitch, rate, thrust = quadrotor_track(snap, position, velocity, yaw_ref, self.hold_gains())
        return VehicleCommand(**base, roll_rad=roll, pitch_rad=pitch, yaw_rate_radps=rate,
                              thrust_normalized=thrust, yaw_rad=yaw_ref)

    def _velocity_integral(self, t_us: int, snap: VehicleSnapshot, position: np.ndarray,
                           velocity: np.ndarray, gains: HoldGains) -> np.ndarray:
        """PX4's velocity-loop integral (MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC), once per sim time.

        Integrated on the first call at a new ``t_us`` only (the command is also asked for
        telemetry), not while landed; bounded to INTEGRAL_LIMIT_MPS2 per axis against wind-up.
        """
        last, self._integral_t_us = self._integral_t_us, t_us
        if last is None or t_us <= last or snap.landed:
            if last is not None and t_us < last:
                self._integral_t_us = last
            return self._vel_integral
        dt = min(t_us - last, MAX_INTEGRAL_STEP_US) * 1e-6
        dv = velocity_setpoint(snap, position, velocity, gains) - snap.velocity_mps
        k = np.array([self._param("MPC_XY_VEL_I_ACC", 0.4)] * 2 + [self._param("MPC_Z_VEL_I_ACC", 2.0)])
        self._vel_integral = np.clip(self._vel_integral + k * dv * dt, -INTEGRAL_LIMIT_MPS2, INTEGRAL_LIMIT_MPS2)
        return self._vel_integral

    def _track_navigator(self, t_us: int, base: dict, nav: NavTarget | None,
                         snap: VehicleSnapshot | None) -> VehicleCommand:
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

    def _track_position_target(self, t_us: int, base: dict, sp: PositionTarget,
                               snap: VehicleSnapshot | None) -> VehicleCommand:
        if snap is None:
            return VehicleCommand(**base)
        yaw_now = euler_zxy_from_quaternion(snap.attitude_q)[2]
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
