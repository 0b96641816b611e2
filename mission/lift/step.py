"""One 10 ms step of the lift mission: guards, reference, estimator, cascade.

This is the function the lift client process calls at every bus step with the
motion-capture state and the IMU acceleration; it returns the FCU command
(roll, pitch, yaw rate, thrust in N) of Sec. 2.6.1. Pure: all memory travels
in :class:`LiftMemory`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from mission.lift.cascade import AttitudeCommand, CascadeInput, cascade_command, integrate_error
from mission.lift.estimator import BgfState, bgf_step, initial_state, mass_estimate, regression
from mission.lift.modes import LiftMode, ModeObservation, next_mode
from mission.lift.params import Experiment, LiftParams
from mission.lift.trajectory import FlatReference, LiftTrajectory, evaluate, retime_last_segment


@dataclass(frozen=True)
class LiftObservation:
    """Inputs of one step.

    Attributes
    ----------
    t : float
        Mission time, s.
    dt : float
        Bus step, s.
    r_q, v_q : ndarray
        Quadrotor position, m, velocity, m/s; ENU; shape (3,) (mocap).
    rotation : ndarray
        Quadrotor R, body FLU to world ENU, shape (3, 3) (mocap).
    r_l, a_l : ndarray
        Load position, m, and acceleration, m/s^2; ENU; shape (3,) (mocap).
    a_q : ndarray
        Quadrotor acceleration, m/s^2, ENU, shape (3,) (IMU specific force
        rotated to world minus g e3, or differentiated mocap).
    airborne : bool
        The quadrotor is off the ground (the estimator is frozen on the ground,
        where the ground reaction enters (2.41)).
    """

    t: float
    dt: float
    r_q: NDArray[np.float64]
    v_q: NDArray[np.float64]
    rotation: NDArray[np.float64]
    r_l: NDArray[np.float64]
    a_l: NDArray[np.float64]
    a_q: NDArray[np.float64]
    airborne: bool = True


@dataclass(frozen=True)
class LiftMemory:
    """State the mission carries between steps.

    Attributes
    ----------
    mode : LiftMode
        Estimated discrete state.
    trajectory : LiftTrajectory
        Current reference (retimed on lift-off when event-triggered).
    last_thrust : float
        Thrust commanded at the previous step, N.
    estimator : BgfState
        BGF estimator state (updated even when not used by the controller).
    z_l0 : float
        Resting height of the load, m.
    t_raise : float or None
        Time of the first Pull -> Raise jump, s.
    error_integral : ndarray
        Integral of r_ref - r_q since the maneuver started, m s, shape (3,)
        (used only when the experiment has integral action).
    """

    mode: LiftMode
    trajectory: LiftTrajectory
    last_thrust: float
    estimator: BgfState
    z_l0: float
    t_raise: float | None = None
    error_integral: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class LiftOutput:
    """Result of one step: the command and what a log wants to show."""

    command: AttitudeCommand
    reference: FlatReference
    mass_estimate: float
    load_mass_used: float = 0.0
    estimator_active: bool = False


def initial_memory(params: LiftParams, experiment: Experiment, t0: float = 0.0) -> LiftMemory:
    """Memory at the start: Setup, hover thrust m_q g, estimator at m_q."""
    traj = params.trajectory(experiment.name, t0)
    return LiftMemory(
        mode=LiftMode.SETUP,
        trajectory=traj,
        last_thrust=params.quad_mass * params.gravity,
        estimator=initial_state(params.quad_mass, params.estimator, params.gravity),
        z_l0=float(experiment.r_l0[2]),
    )


def estimator_active(mode: LiftMode, airborne: bool) -> bool:
    """Whether (2.41) describes the data: Setup (quad alone) or Raise (quad + load), airborne.

    In Pull the ground holds the load through the cable: the quadrotor does not
    accelerate under a growing thrust, which (2.41) would read as a growing mass
    (the closed-loop failure noted in docs/lift-algorithms.md). Adaptation is
    frozen there and on the ground, keeping theta and P.
    """
    return airborne and mode in (LiftMode.SETUP, LiftMode.RAISE)


def lift_step(
    memory: LiftMemory, obs: LiftObservation, params: LiftParams, experiment: Experiment
) -> tuple[LiftMemory, LiftOutput]:
    """Advance the mission by one bus step.

    Order: guards of H on the new measurements and the last thrust; on the
    first lift-off, retime the last segment if event-triggered (Sec. 2.5.2);
    BGF update with the regressor of the last command, (2.42)-(2.45), only
    while :func:`estimator_active`; then the cascade controller (2.46)-(2.51)
    on the reference (2.30).
    """
    guards = params.guards
    if not experiment.load_mass_known:
        # m_l unknown: (2.16) cannot be evaluated; the state-based guard remains.
        guards = replace(guards, load_mass=float("inf"))
    mode = next_mode(
        memory.mode,
        ModeObservation(obs.r_q, obs.rotation, obs.r_l, memory.z_l0, memory.last_thrust),
        guards,
    )
    traj, t_raise = memory.trajectory, memory.t_raise
    if mode == LiftMode.RAISE and t_raise is None:
        t_raise = obs.t
        if experiment.event_triggered and len(traj.segments) > 1:
            traj = retime_last_segment(traj, obs.t)
    est = memory.estimator
    active = estimator_active(mode, obs.airborne)
    if active:
        w, y = regression(memory.last_thrust, obs.rotation, obs.a_q, params.estimator, params.gravity)
        est = bgf_step(est, w, y, obs.dt, params.estimator)
    m_hat = mass_estimate(est, params.estimator)
    load_mass = params.load_mass
    if not experiment.load_mass_known:
        load_mass = max(0.0, m_hat - params.quad_mass) if experiment.use_estimator else 0.0
    elif experiment.use_estimator and mode == LiftMode.RAISE:
        load_mass = max(0.0, m_hat - params.quad_mass)
    if experiment.event_triggered and t_raise is None and len(traj.segments) > 1:
        first = traj.segments[0]
        ref = evaluate(LiftTrajectory((first,)), obs.t)
    else:
        ref = evaluate(traj, obs.t)
    gains = params.cascade.with_switching(experiment.switching)
    if experiment.event_triggered and mode == LiftMode.PULL and t_raise is None:
        # The reference is held at r_pull, so (2.15) with no tracking error never grows
        # the tension; pull with a margin over the load weight until (2.16) fires.
        gains = replace(gains, switching=False)
        load_mass = params.load_mass * (1.0 + params.pull_margin)
    integral = memory.error_integral
    if experiment.integral_action and obs.airborne:
        integral = integrate_error(integral, ref.position, obs.r_q, obs.dt, gains)
    cmd = cascade_command(
        CascadeInput(
            obs.r_q, obs.v_q, obs.rotation, obs.r_l, obs.a_l, mode, memory.last_thrust,
            params.quad_mass, load_mass, params.gravity,
        ),
        ref.position, ref.velocity, ref.acceleration, gains,
        integral if experiment.integral_action else None,
    )
    new_memory = LiftMemory(mode, traj, cmd.thrust, est, memory.z_l0, t_raise, integral)
    return new_memory, LiftOutput(cmd, ref, m_hat, load_mass, active)
