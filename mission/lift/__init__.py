"""Lift of a cable-suspended load by a quadrotor (dissertation Chapter 2).

Pure functions only: trajectory (2.23)-(2.31), hybrid-mode guards (2.10)-(2.20),
cascade controller (2.46)-(2.51), geometric controller (2.32)-(2.40), BGF mass
estimator (2.41)-(2.45), and the per-step composition :func:`lift_step`.
"""

from mission.lift.cascade import AttitudeCommand, CascadeGains, CascadeInput, cascade_command
from mission.lift.estimator import BgfParams, BgfState, bgf_step, initial_state, mass_estimate, regressor
from mission.lift.geometric import GeometricGains, RigidBodyState, ThrustMoment, geometric_control, system_mass
from mission.lift.modes import GuardParams, LiftMode, ModeObservation, next_mode, pull_tension, raise_tension
from mission.lift.params import Experiment, LiftParams, load_params
from mission.lift.step import LiftMemory, LiftObservation, LiftOutput, initial_memory, lift_step
from mission.lift.trajectory import FlatReference, LiftTrajectory, Segment, evaluate, lift_trajectory

__all__ = [
    "AttitudeCommand", "BgfParams", "BgfState", "CascadeGains", "CascadeInput", "Experiment", "FlatReference",
    "GeometricGains", "GuardParams", "LiftMemory", "LiftMode", "LiftObservation", "LiftOutput", "LiftParams",
    "LiftTrajectory", "ModeObservation", "RigidBodyState", "Segment", "ThrustMoment", "bgf_step",
    "cascade_command", "evaluate", "geometric_control", "initial_memory", "initial_state", "lift_step",
    "lift_trajectory", "load_params", "mass_estimate", "next_mode", "pull_tension", "raise_tension",
    "regressor", "system_mass",
]
