"""Hybrid mode of the lift maneuver as the mission observes it, Sec. 2.2.2-2.3.

The mission sees the quadrotor pose and the load position from motion capture
(100 Hz, Sec. 2.6.2) and knows the thrust it commanded; it never measures the
cable tension directly. The guards of the automaton H are evaluated from those:

* Setup -> Pull, (2.10): ||r_q - r_l|| >= l (mocap distance, with a tolerance).
* Pull -> Raise, (2.16): T > m_l g, T from the Pull equilibrium (2.15) with the
  last thrust command and the measured attitude; or, state-based, the load seen
  by mocap more than eps above its resting height (needs no m_l).
* Pull -> Setup, (2.17): T <= eps with the cable no longer taut by (2.10), or the
  distance falls clearly below l.
* Raise -> Pull, (2.20): |z_l - z_l0| <= eps, and the Pull tension (2.15) is back
  below the load weight (without the second condition (2.20) would already hold
  at the instant of lift-off and the automaton would chatter).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

_E3 = np.array([0.0, 0.0, 1.0])


class LiftMode(enum.IntEnum):
    """Discrete state q of the hybrid automaton H, Sec. 2.3."""

    SETUP = 0
    PULL = 1
    RAISE = 2


@dataclass(frozen=True)
class GuardParams:
    """Thresholds of the guards.

    Attributes
    ----------
    cable_length : float
        l, m.
    load_mass : float
        m_l used by (2.16), kg (nominal or estimated).
    quad_mass : float
        m_q, kg.
    gravity : float
        g, m/s^2.
    tension_epsilon : float
        eps of (2.17), N.
    ground_epsilon : float
        eps of (2.20), m.
    length_tolerance : float
        Taut when ||r_q - r_l|| >= l - length_tolerance, m; absorbs mocap noise
        and the finite size of markers.
    slack_margin : float
        Pull -> Setup also when ||r_q - r_l|| < l - slack_margin, m.
    """

    cable_length: float
    load_mass: float
    quad_mass: float
    gravity: float = 9.81
    tension_epsilon: float = 0.05
    ground_epsilon: float = 0.01
    length_tolerance: float = 0.01
    slack_margin: float = 0.03


@dataclass(frozen=True)
class ModeObservation:
    """What the mission knows at one step.

    Attributes
    ----------
    r_q : ndarray
        Quadrotor position, m, ENU, shape (3,).
    rotation : ndarray
        R, body to world, shape (3, 3).
    r_l : ndarray
        Load position, m, ENU, shape (3,).
    z_l0 : float
        Load height when resting on the ground, m.
    thrust : float
        Last commanded collective thrust F, N.
    """

    r_q: NDArray[np.float64]
    rotation: NDArray[np.float64]
    r_l: NDArray[np.float64]
    z_l0: float
    thrust: float


def cable_direction(r_q: ArrayLike, r_l: ArrayLike) -> NDArray[np.float64]:
    """Unit vector mu from the load to the quadrotor, (2.5); e3 if they coincide."""
    d = np.asarray(r_q, dtype=float) - np.asarray(r_l, dtype=float)
    n = np.linalg.norm(d)
    return d / n if n > 1e-9 else _E3.copy()


def pull_tension(
    thrust: float, rotation: ArrayLike, quad_mass: float, gravity: float = 9.81, mu: ArrayLike | None = None
) -> float:
    """Cable tension in the Pull equilibrium, (2.15).

    Without ``mu`` this is the text's T = ||F R e3 - m_q g e3||. With the cable
    direction ``mu`` it is max(0, mu . (F R e3 - m_q g e3)): a cable only pulls,
    so a net force pointing away from the load (the quadrotor sinking) reads as
    a slack cable instead of a positive tension. Both agree at equilibrium.
    """
    r = np.asarray(rotation, dtype=float)
    net = thrust * r[:, 2] - quad_mass * gravity * _E3
    if mu is None:
        return float(np.linalg.norm(net))
    return float(max(0.0, np.dot(net, np.asarray(mu, dtype=float))))


def raise_tension(load_acceleration: ArrayLike, load_mass: float, gravity: float = 9.81) -> float:
    """Cable tension with the load in the air, T = ||m_l a_l + m_l g e3||, (2.19)."""
    return float(load_mass * np.linalg.norm(np.asarray(load_acceleration, dtype=float) + gravity * _E3))


def next_mode(mode: LiftMode, obs: ModeObservation, p: GuardParams) -> LiftMode:
    """One evaluation of the guards G of H, Sec. 2.3; at most one jump per call.

    Parameters
    ----------
    mode : LiftMode
        Current mode estimate.
    obs : ModeObservation
    p : GuardParams

    Returns
    -------
    LiftMode
        Mode after the jump (or the same mode).
    """
    dist = float(np.linalg.norm(obs.r_q - obs.r_l))
    weight = p.load_mass * p.gravity
    if mode == LiftMode.SETUP:
        return LiftMode.PULL if dist >= p.cable_length - p.length_tolerance else mode
    mu = cable_direction(obs.r_q, obs.r_l)
    tension = pull_tension(obs.thrust, obs.rotation, p.quad_mass, p.gravity, mu)
    on_ground = abs(obs.r_l[2] - obs.z_l0) <= p.ground_epsilon
    if mode == LiftMode.PULL:
        # (2.17) from the commanded thrust is only evidence of slack once the cable is no
        # longer taut by the (2.10) test: near hover F ~ m_q g gives T ~ 0 at every step,
        # and without this hysteresis Setup and Pull would alternate each step.
        slack = dist < p.cable_length - p.length_tolerance and tension <= p.tension_epsilon
        if slack or dist < p.cable_length - p.slack_margin:
            return LiftMode.SETUP
        if tension > weight or obs.r_l[2] - obs.z_l0 > p.ground_epsilon:
            return LiftMode.RAISE
        return mode
    if on_ground and tension <= weight:
        return LiftMode.PULL
    return mode
