"""The lift mission as a MAVLink client of one quadrotor (Sec. 2.6.1-2.6.2), transport-free.

:class:`LiftClient` turns what the mission receives at a bus step (the motion-capture
samples ``mocap/<quad>`` and the vehicle's MAVLink frames) into the MAVLink frames it sends
(``mav/<sysid>/in``). As in the dissertation's experiments (Sec. 2.6.2) it sees poses only:
velocities and the load acceleration come from numeric differentiation and a fifth-order
FIR (mission.kit.differentiator), and "in the air" means 2 cm above where the quadrotor stood. It commands the vehicle only with SET_ATTITUDE_TARGET (roll, pitch,
yaw rate, normalized thrust: the AscTec FCU input Upsilon of Sec. 2.6.1), after arming it
and switching it to OFFBOARD, and takes the acceleration of (2.41) from HIGHRES_IMU,
which it requests at the mocap rate with MAV_CMD_SET_MESSAGE_INTERVAL.

Phases: ``PREFLIGHT`` (stream idle setpoints, arm, OFFBOARD), ``TAKEOFF`` (minimum-jerk
climb from the ground to r_q0 with the Setup controller, then a hold), ``LIFT`` (the
maneuver, :func:`mission.lift.step.lift_step`, with mission time 0 at its start).
All MAVLink goes through the kit's :class:`mission.kit.link.OffboardLink` (its client and
its arm/OFFBOARD handshake). No zenoh and no
clock here: the participant and the in-process harness both call it.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import euler_zxy_from_rotation, rotation_from_quaternion
from bridge.schemas.mocap import MocapSample
from mission.lift.cascade import (
    CascadeInput, bumpless_integral, cable_force, cascade_command, integrate_error,
)
from mission.lift.modes import LiftMode
from mission.lift.params import Experiment, LiftParams
from mission.lift.record import LiftRecord, lift_record
from mission.lift.step import LiftMemory, LiftObservation, initial_memory, lift_step
from mission.lift.trajectory import LiftTrajectory, Segment, evaluate
from mission.kit.differentiator import MocapDifferentiator
from mission.kit.link import OffboardLink
from vehicles.mav.client import Imu

log = logging.getLogger(__name__)
_E3 = np.array([0.0, 0.0, 1.0])
AIRBORNE_HEIGHT_M = 0.02  # above the first mocap height: the quadrotor has left the ground


class Phase(enum.IntEnum):
    """Where the mission is (CARRY to CLIMB: placing the load, PICKUP: hooking it first,
    mission.lift.place; PICKUP is numbered last so the others keep their CSV values)."""

    PREFLIGHT = 0
    TAKEOFF = 1
    LIFT = 2
    CARRY = 3
    LOWER = 4
    RELEASE = 5
    CLIMB = 6
    PICKUP = 7


@dataclass(frozen=True)
class ClientConfig:
    """How the client talks to its vehicle.

    Attributes
    ----------
    target_system : int
        MAVLink system id of the quadrotor.
    max_total_thrust_n : float
        Thrust of normalized command 1, N (the vehicle's 4 f_max).
    system_id, component_id : int
        The mission's own MAVLink ids (an onboard/offboard computer).
    takeoff_s : float
        Duration of the minimum-jerk climb to r_q0, s.
    settle_s : float
        Hold at r_q0 before the maneuver starts, s.
    imu_rate_hz : float
        HIGHRES_IMU rate requested from the vehicle, Hz (mocap rate, Sec. 2.6.2).
    step_s : float
        Bus step, s (the controller's sample time).
    fir_taps : int
        Length of the moving-average FIR on the differentiated mocap velocities and load
        acceleration (6: fifth order, Sec. 2.6.2).
    """

    target_system: int
    max_total_thrust_n: float
    system_id: int = 245
    component_id: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
    takeoff_s: float = 3.0
    settle_s: float = 1.0
    imu_rate_hz: float = 100.0
    step_s: float = 0.01
    fir_taps: int = 6


class LiftClient:
    """Lift mission client (see the module docstring)."""

    def __init__(self, params: LiftParams, experiment: Experiment, config: ClientConfig) -> None:
        self.params, self.experiment, self.config = params, experiment, config
        self.link = OffboardLink(config.target_system, system_id=config.system_id,
                                 component_id=config.component_id, telemetry=(Imu,))
        self.mav = self.link.mav
        self.phase = Phase.PREFLIGHT
        self._takeoff: LiftTrajectory | None = None
        self.t_lift0_us: int | None = None
        self.memory: LiftMemory | None = None
        self._last_thrust = 0.0
        self._takeoff_integral = np.zeros(3)
        self._quad_motion = MocapDifferentiator(config.fir_taps)
        self._load_motion = MocapDifferentiator(config.fir_taps)
        self._ground_z: float | None = None
        self.imu_used = 0
        self.imu_missing = 0

    # --- MAVLink -------------------------------------------------------------------------
    @property
    def armed_ack(self) -> bool:
        """Whether the vehicle accepted the arm command."""
        return self.link.armed_ack

    @property
    def offboard_ack(self) -> bool:
        """Whether the vehicle accepted the switch to OFFBOARD."""
        return self.link.offboard_ack

    @property
    def refused(self) -> list[str]:
        """Every COMMAND_ACK that did not accept, as "command <MAV_CMD> result <MAV_RESULT>"."""
        return self.link.refused

    def _setpoint(self, t_us: int, roll: float, pitch: float, yaw: float, yaw_rate: float,
                  thrust_n: float) -> None:
        thrust = min(max(float(thrust_n) / self.config.max_total_thrust_n, 0.0), 1.0)
        self.mav.attitude_setpoint(t_us, roll, pitch, yaw, yaw_rate, thrust)

    # --- one step ------------------------------------------------------------------------
    def step(self, t_us: int, state: MocapSample | None, frames: bytes = b"") -> tuple[list[bytes], LiftRecord | None]:
        """Consume one step's observations and return the frames to send and a log row.

        Parameters
        ----------
        t_us : int
            Bus time of this step, us.
        state : MocapSample or None
            Latest mocap sample of the quadrotor and its load (None before the first one).
        frames : bytes
            MAVLink frames the vehicle sent at the previous step, concatenated.
        """
        imu = [m for m in self.mav.receive(frames, t_us) if isinstance(m, Imu)]
        force = imu[-1].specific_force_mps2 if imu else None  # the vehicle's newest reading
        row = None
        if self.mav.last(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL) is None:
            self.mav.request_interval(mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, self.config.imu_rate_hz)
        if state is None:
            self._setpoint(t_us, 0.0, 0.0, 0.0, 0.0, 0.0)
        elif self.phase == Phase.PREFLIGHT:
            self._preflight(t_us, state)
        else:
            row = self._fly(t_us, state, force)
        out = self.mav.take_frames()
        return ([out] if out else []), row

    def _preflight(self, t_us: int, state: MocapSample) -> None:
        self._setpoint(t_us, 0.0, 0.0, 0.0, 0.0, 0.0)
        # the client resends each command until its ACK; one that ends refused or timed out
        # keeps the mission here (summary: refused_commands)
        if self.link.advance():
            t0 = t_us * 1e-6
            seg = Segment(t0, self.config.takeoff_s, np.asarray(state.position, float), self.experiment.r_q0)
            self._takeoff = LiftTrajectory((seg,))
            self.t_lift0_us = t_us + round((self.config.takeoff_s + self.config.settle_s) * 1e6)
            self.phase = Phase.TAKEOFF

    def _observation(self, t_us: int, state: MocapSample, force: NDArray[np.float64] | None) -> LiftObservation:
        dt = self.config.step_s
        r = rotation_from_quaternion(state.attitude_q)
        r_q = np.asarray(state.position, float)
        r_l = np.asarray(state.load_position if state.load_position is not None else self.experiment.r_l0, float)
        # Sec. 2.6.2: velocities by numeric differentiation, low-passed by a fifth-order FIR;
        # the load acceleration of (2.19) is the filtered difference of the filtered velocity
        # (unfiltered, the impulses of cable re-tautening sustain a bounce).
        v_q, a_q_mocap = self._quad_motion.update(state.t_us, r_q)
        _, a_l = self._load_motion.update(state.t_us, r_l)
        if force is not None:
            a_q = r @ force - self.params.gravity * _E3
            self.imu_used += 1
        else:
            a_q = a_q_mocap
            self.imu_missing += 1
        if self._ground_z is None:
            self._ground_z = float(r_q[2])
        # mission time; NaN while a pickup has not yet fixed when the maneuver starts
        t = math.nan if self.t_lift0_us is None else (t_us - self.t_lift0_us) * 1e-6
        return LiftObservation(t, dt, r_q, v_q, r, r_l, a_l, a_q,
                               airborne=bool(r_q[2] > self._ground_z + AIRBORNE_HEIGHT_M))


    def _fly(self, t_us: int, state: MocapSample, force: NDArray[np.float64] | None) -> LiftRecord:
        obs = self._observation(t_us, state, force)
        integral_action = self.experiment.integral_action
        if self.phase == Phase.TAKEOFF and t_us >= self.t_lift0_us:
            self.phase = Phase.LIFT
            memory = replace(initial_memory(self.params, self.experiment), z_l0=float(obs.r_l[2]))
            if integral_action:
                # Hand over from the takeoff controller (T = 0) to the experiment's one:
                # bumpless, as if the experiment's controller had flown the hover.
                setup = CascadeInput(obs.r_q, obs.v_q, obs.rotation, obs.r_l, obs.a_l, LiftMode.SETUP,
                                     self._last_thrust, self.params.quad_mass, self.params.load_mass,
                                     self.params.gravity)
                change = cable_force(setup, self.experiment.switching)
                memory = replace(memory, error_integral=bumpless_integral(
                    self._takeoff_integral, change, self.params.quad_mass, self.params.cascade))
            self.memory = memory
        if self.phase in (Phase.TAKEOFF, Phase.PICKUP):
            ref = evaluate(self._takeoff, t_us * 1e-6)
            gains = self.params.cascade.with_switching(True)
            integral = None
            if integral_action:
                if obs.airborne:
                    self._takeoff_integral = integrate_error(self._takeoff_integral, ref.position, obs.r_q,
                                                             obs.dt, gains)
                integral = self._takeoff_integral
            cmd = cascade_command(
                CascadeInput(obs.r_q, obs.v_q, obs.rotation, obs.r_l, obs.a_l, LiftMode.SETUP,
                             self._last_thrust, self.params.quad_mass, 0.0, self.params.gravity),
                ref.position, ref.velocity, ref.acceleration, gains, integral)
            mode, m_hat, m_l, active = LiftMode.SETUP, self.params.quad_mass, 0.0, False
        else:
            self.memory, out = lift_step(self.memory, obs, self.params, self.experiment)
            ref, cmd, mode = out.reference, out.command, self.memory.mode
            m_hat, m_l, active = out.mass_estimate, out.load_mass_used, out.estimator_active
        self._last_thrust = cmd.thrust
        yaw = euler_zxy_from_rotation(cmd.rotation)[2]
        self._setpoint(t_us, cmd.roll, cmd.pitch, yaw, cmd.yaw_rate, cmd.thrust)
        return lift_record(t_us / 1e6, obs.t, self.phase, mode, obs.r_q, obs.v_q, obs.r_l, ref.position,
                           ref.velocity, m_hat, m_l, active, cmd, obs.a_q)
