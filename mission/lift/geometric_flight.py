"""One bus step of the lift mission flown by the geometric controller, Sec. 2.4-2.5.

The simulations of Sec. 2.5 fly (2.32)-(2.40) instead of the cascade of Sec. 2.6. This
is the pure step function the lift client calls at every bus step with the mocap state
and the IMU acceleration, like :func:`mission.lift.step.lift_step`; it returns the
collective thrust and the body-rate setpoint Omega_cmd = Omega_des - K_Omega^-1 K_R e_R
that the vehicle's rate loop turns into the moment (2.40) (docs/lift.md, "Simulations of
Sec. 2.5"). All memory travels in :class:`GeometricMemory`.

Mass of (2.33), by experiment:

* known mass, no estimator (Sec. 2.5.1): m~ of (2.34), m_q in Setup, m_q + m_l otherwise
  (in Pull the ramp below when the experiment has one);
* estimator (Sec. 2.5.2, Fig. 2.10): the BGF estimate m^ of (2.41)-(2.45), adapted in
  Setup and Raise and frozen in Pull (the ground holds the load there, see
  :func:`mission.lift.step.estimator_active`); at lift-off it restarts from the mass the
  thrust was holding, F / g, with P = P_0 (the system mass has just jumped);
* no estimator and m_l unknown (Fig. 2.11): m_q throughout.

With the reference held at r_pull until (2.16) (event-triggered, Sec. 2.5.2) nothing in
(2.33) raises the thrust once the quadrotor hovers there; the Pull mode of Sec. 2.3 says
"the total thrust F has to be increased" (and Sec. 2.5.1: "the quadrotor can reach a
hovering position over the load while its thrust is increased"): in Pull, m~ is the mass
used when Pull began plus ``pull_ramp_n_per_s`` times the time spent in Pull, over g (it
needs no m_l, so it also serves the unknown mass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from mission.lift.estimator import BgfState, bgf_step, initial_state, mass_estimate, regression, restart_at
from mission.lift.geometric import RigidBodyState, ThrustRates, geometric_rates, system_mass
from mission.lift.modes import LiftMode, ModeObservation, next_mode
from mission.lift.params import Experiment, LiftParams
from mission.lift.step import LiftObservation, estimator_active
from mission.lift.trajectory import FlatReference, LiftTrajectory, evaluate, retime_last_segment


@dataclass(frozen=True)
class GeometricMemory:
    """State the geometric mission carries between steps.

    Attributes
    ----------
    mode : LiftMode
        Estimated discrete state.
    trajectory : LiftTrajectory
        Current reference (last segment retimed at lift-off when event-triggered).
    last_thrust : float
        Thrust commanded at the previous step, N ((2.15) of the guards, regressor (2.42)).
    estimator : BgfState
        BGF state (adapted only when the experiment uses the estimator).
    z_l0 : float
        Resting height of the load, m.
    t_pull : float or None
        Time the current stay in Pull began, s.
    t_raise : float or None
        Time of the first Pull -> Raise jump, s.
    mass : float
        m~ used at the previous step, kg.
    pull_base : float
        m~ when the current stay in Pull began, kg: the thrust ramp starts from it, so a
        load that touches down again (Raise -> Pull) is pulled on without a thrust drop.
    """

    mode: LiftMode
    trajectory: LiftTrajectory
    last_thrust: float
    estimator: BgfState
    z_l0: float
    t_pull: float | None = None
    t_raise: float | None = None
    mass: float = 0.0
    pull_base: float = 0.0


@dataclass(frozen=True)
class GeometricOutput:
    """Result of one step.

    Attributes
    ----------
    command : ThrustRates
        F, N, and Omega_cmd, rad/s body FLU, with R_des and e_R.
    reference : FlatReference
    mass_used : float
        m~ in (2.33), kg.
    mass_estimate : float
        BGF estimate of m_q + m_l, kg; NaN when the experiment uses no estimator.
    estimator_active : bool
    """

    command: ThrustRates
    reference: FlatReference
    mass_used: float
    mass_estimate: float
    estimator_active: bool


def geometric_memory(params: LiftParams, experiment: Experiment, z_l0: float, t0: float = 0.0) -> GeometricMemory:
    """Memory at the start of the maneuver: Setup, hover thrust m_q g, estimate m_q."""
    return GeometricMemory(
        mode=LiftMode.SETUP,
        trajectory=params.trajectory(experiment.name, t0),
        last_thrust=params.quad_mass * params.gravity,
        estimator=initial_state(params.quad_mass, params.estimator, params.gravity),
        z_l0=float(z_l0),
        mass=params.quad_mass,
    )


def _mass(mode: LiftMode, m_hat: float, pull_s: float, pull_base: float, params: LiftParams,
          experiment: Experiment) -> float:
    """m~ of (2.33), see the module docstring; ``pull_s`` is the time spent in Pull, s."""
    if mode == LiftMode.PULL and experiment.pull_ramp_n_per_s > 0.0:
        return pull_base + experiment.pull_ramp_n_per_s * pull_s / params.gravity
    if experiment.use_estimator:
        return m_hat
    if experiment.load_mass_known:
        return system_mass(mode, params.quad_mass, params.load_mass)  # (2.34)
    return params.quad_mass  # "mass of the system always equal to the mass of the quadrotor"


def geometric_step(
    memory: GeometricMemory, obs: LiftObservation, params: LiftParams, experiment: Experiment
) -> tuple[GeometricMemory, GeometricOutput]:
    """Advance the mission by one bus step.

    Order: guards of H on the new measurements and the last thrust; on the first
    lift-off, retime the last segment if event-triggered and restart the estimator
    from F / g; BGF update with the regressor of the last command while
    :func:`estimator_active`; then (2.32)-(2.38) with the mass of the module docstring.
    """
    guards = params.guards
    if not experiment.load_mass_known:
        guards = replace(guards, load_mass=float("inf"))  # (2.16) needs m_l: state-based guard only
    mode = next_mode(memory.mode, ModeObservation(obs.r_q, obs.rotation, obs.r_l, memory.z_l0,
                                                  memory.last_thrust), guards)
    t_pull = memory.t_pull if mode == LiftMode.PULL else None
    pull_base = memory.pull_base
    if mode == LiftMode.PULL and memory.mode != LiftMode.PULL:
        t_pull, pull_base = obs.t, memory.mass
    traj, t_raise, est = memory.trajectory, memory.t_raise, memory.estimator
    if mode == LiftMode.RAISE and t_raise is None:
        t_raise = obs.t
        if experiment.event_triggered and len(traj.segments) > 1:
            traj = retime_last_segment(traj, obs.t)
        if experiment.use_estimator:
            est = restart_at(est, memory.last_thrust / params.gravity, params.estimator)
    active = experiment.use_estimator and estimator_active(mode, obs.airborne)
    if active:
        w, y = regression(memory.last_thrust, obs.rotation, obs.a_q, params.estimator, params.gravity)
        est = bgf_step(est, w, y, obs.dt, params.estimator)
    m_hat = mass_estimate(est, params.estimator)
    mass = _mass(mode, m_hat, 0.0 if t_pull is None else obs.t - t_pull, pull_base, params, experiment)
    if experiment.event_triggered and t_raise is None and len(traj.segments) > 1:
        ref = evaluate(LiftTrajectory(traj.segments[:1]), obs.t)  # hold r_pull until (2.16)
    else:
        ref = evaluate(traj, obs.t)
    state = RigidBodyState(obs.r_q, obs.v_q, obs.rotation, np.zeros(3))
    cmd = geometric_rates(state, ref.position, ref.velocity, ref.acceleration, ref.jerk, mass,
                          params.geometric, params.gravity)
    new = GeometricMemory(mode, traj, cmd.thrust, est, memory.z_l0, t_pull, t_raise, mass, pull_base)
    return new, GeometricOutput(cmd, ref, mass, m_hat if experiment.use_estimator else math.nan, active)

