"""Cascade position controller by nonlinear dynamic inversion, (2.46)-(2.51).

Outer loop of Fig. 2.12(b): the PD law (2.51) gives a pseudo-control
acceleration a_q, which (2.49)-(2.50) invert into roll, pitch and collective
thrust for the AscTec FCU attitude loop (:func:`mission.kit.inversion.invert_dynamics`
with the limits of :class:`CascadeGains`), with the cable tension T mu of (2.46)
chosen by mode as in (2.47). Roll and pitch follow the z-x-y convention of
(2.48); the caller turns the desired rotation into whatever its link needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bridge.geometry import euler_zxy_from_rotation, rotation_from_euler_zxy
from mission.kit.inversion import InversionLimits, invert_dynamics
from mission.lift.modes import LiftMode, cable_direction, pull_tension, raise_tension

_E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class CascadeGains:
    """Gains of (2.51) and the limits of the inversion they feed.

    Attributes
    ----------
    k_p : ndarray
        Diagonal of K_p, 1/s^2, shape (3,).
    k_v : ndarray
        Diagonal of K_v, 1/s, shape (3,).
    k_yaw : float
        Yaw-hold gain, 1/s: yaw-rate command -k_yaw * psi (the text commands 0).
    limits : InversionLimits
        Tilt and vertical-force limits of the inversion (2.50).
    switching : bool
        True: T from (2.47) by mode (Experiment 1). False: T mu = m_l g e3 in
        every mode (the no-switching controller of Experiment 2).
    k_i : ndarray
        Diagonal of an integral gain K_i on the position error, 1/s^3, shape (3,);
        zeros (the default) is (2.51) as printed. The hardware experiments use it
        (docs/lift.md, decision 9).
    integral_limit : float
        Clamp on each component of K_i times the error integral, m/s^2 (anti-windup).
    """

    k_p: NDArray[np.float64]
    k_v: NDArray[np.float64]
    k_yaw: float = 1.0
    limits: InversionLimits = field(default_factory=InversionLimits)
    switching: bool = True
    k_i: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    integral_limit: float = 4.0

    def with_switching(self, switching: bool) -> CascadeGains:
        """These gains with ``switching`` set."""
        return replace(self, switching=switching)


@dataclass(frozen=True)
class CascadeInput:
    """Observations of the cascade at one step.

    Attributes
    ----------
    r_q, v_q : ndarray
        Quadrotor position, m, and velocity, m/s; ENU; shape (3,).
    rotation : ndarray
        Measured R, body to world, shape (3, 3).
    r_l : ndarray
        Load position, m, ENU, shape (3,).
    a_l : ndarray
        Load acceleration, m/s^2, ENU, shape (3,) (for (2.19) in Raise).
    mode : LiftMode
        Estimated discrete state.
    last_thrust : float
        Thrust commanded at the previous step, N (for (2.15) in Pull).
    quad_mass, load_mass : float
        m_q and m_l (nominal or estimated), kg.
    gravity : float
        g, m/s^2.
    """

    r_q: NDArray[np.float64]
    v_q: NDArray[np.float64]
    rotation: NDArray[np.float64]
    r_l: NDArray[np.float64]
    a_l: NDArray[np.float64]
    mode: LiftMode
    last_thrust: float
    quad_mass: float
    load_mass: float
    gravity: float = 9.81


@dataclass(frozen=True)
class AttitudeCommand:
    """Input Upsilon = [phi, theta, psi_dot, F] of the FCU, Sec. 2.6.1.

    Attributes
    ----------
    roll, pitch : float
        phi, theta of (2.48), rad (z-x-y sequence, FLU body, ENU world).
    yaw_rate : float
        psi_dot, rad/s.
    thrust : float
        Collective thrust F, N (the caller normalises it).
    rotation : ndarray
        Desired R of (2.48) with the measured yaw, shape (3, 3).
    """

    roll: float
    pitch: float
    yaw_rate: float
    thrust: float
    rotation: NDArray[np.float64]


def pseudo_acceleration(
    r_ref: ArrayLike, v_ref: ArrayLike, a_ref: ArrayLike, r_q: ArrayLike, v_q: ArrayLike, gains: CascadeGains,
    error_integral: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """PD pseudo-control a_q = a_ref + K_v (v_ref - v_q) + K_p (r_ref - r_q), (2.51).

    With ``error_integral`` (the integral of r_ref - r_q, m s) the term K_i times it
    is added: (2.51) with integral action (docs/lift.md, decision 9).
    """
    a_q = (
        np.asarray(a_ref, dtype=float)
        + gains.k_v * (np.asarray(v_ref, dtype=float) - np.asarray(v_q, dtype=float))
        + gains.k_p * (np.asarray(r_ref, dtype=float) - np.asarray(r_q, dtype=float))
    )
    if error_integral is not None:
        a_q = a_q + gains.k_i * np.asarray(error_integral, dtype=float)
    return a_q


def cable_force(obs: CascadeInput, switching: bool = True) -> NDArray[np.float64]:
    """Tension force T mu on the quadrotor side, with T from (2.47), N, shape (3,).

    Pull uses (2.15) with the previous thrust command (the current one is the
    unknown being solved for); Raise uses (2.19) with the load acceleration.
    ``switching=False`` is Experiment 2's controller, blind to the modes: T = m_l g
    throughout, on a load taken to hang at rest below the quadrotor, mu = e3
    (docs/lift.md, decision 9).
    """
    if not switching:
        return obs.load_mass * obs.gravity * _E3
    if obs.mode == LiftMode.SETUP:
        return np.zeros(3)
    mu = cable_direction(obs.r_q, obs.r_l)
    if obs.mode == LiftMode.PULL:
        return pull_tension(obs.last_thrust, obs.rotation, obs.quad_mass, obs.gravity, mu) * mu
    return raise_tension(obs.a_l, obs.load_mass, obs.gravity) * mu


def integrate_error(
    error_integral: ArrayLike, r_ref: ArrayLike, r_q: ArrayLike, dt: float, gains: CascadeGains
) -> NDArray[np.float64]:
    """One step of the integral of r_ref - r_q, m s, clamped so |K_i I| <= integral_limit per axis."""
    integral = np.asarray(error_integral, dtype=float) + (np.asarray(r_ref, dtype=float) - np.asarray(r_q, dtype=float)) * dt
    bound = _integral_bound(gains)
    return np.clip(integral, -bound, bound)


def _integral_bound(gains: CascadeGains) -> NDArray[np.float64]:
    """Largest |I| per axis, m s: integral_limit / K_i (0 where K_i = 0)."""
    return np.divide(gains.integral_limit, gains.k_i, out=np.zeros(3), where=gains.k_i > 0)


def bumpless_integral(
    error_integral: ArrayLike, tension_force_change: ArrayLike, quad_mass: float, gains: CascadeGains
) -> NDArray[np.float64]:
    """Integral that keeps the thrust vector continuous when the feed-forward T mu jumps.

    Bumpless transfer: a controller handing over to one whose (2.46) feed-forward differs
    by ``tension_force_change`` (N, shape (3,)) starts with K_i I lowered by that change
    over m_q, so f of (2.50) is the same at the hand-over, as if the new controller had
    been flying the hover before it (docs/lift.md, decision 9). Axes with K_i = 0 keep I.
    """
    change = np.asarray(tension_force_change, dtype=float) / quad_mass
    shift = np.divide(change, gains.k_i, out=np.zeros(3), where=gains.k_i > 0)
    bound = _integral_bound(gains)
    return np.clip(np.asarray(error_integral, dtype=float) - shift, -bound, bound)


def cascade_command(
    obs: CascadeInput, r_ref: ArrayLike, v_ref: ArrayLike, a_ref: ArrayLike, gains: CascadeGains,
    error_integral: ArrayLike | None = None,
) -> AttitudeCommand:
    """Full outer-loop step of Fig. 2.12(b): (2.51), (2.47), (2.50).

    Parameters
    ----------
    obs : CascadeInput
    r_ref, v_ref, a_ref : array_like
        Reference of (2.30), m, m/s, m/s^2, ENU, shape (3,).
    gains : CascadeGains
    error_integral : array_like, optional
        Integral of r_ref - r_q, m s, shape (3,), for the K_i term.

    Returns
    -------
    AttitudeCommand
    """
    a_q = pseudo_acceleration(r_ref, v_ref, a_ref, obs.r_q, obs.v_q, gains, error_integral)
    tf = cable_force(obs, gains.switching)
    yaw = euler_zxy_from_rotation(obs.rotation)[2]
    roll, pitch, thrust = invert_dynamics(a_q, tf, obs.quad_mass, yaw, obs.gravity, gains.limits)
    return AttitudeCommand(roll, pitch, -gains.k_yaw * yaw, thrust, rotation_from_euler_zxy(roll, pitch, yaw))
