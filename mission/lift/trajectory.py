"""Minimum-jerk via-point trajectory for the lift maneuver, (2.23)-(2.31).

The reference for the quadrotor goes r_q0 -> r_pull -> r_qf (Fig. 2.5), each
segment starting and ending at rest. Each segment and axis is the solution of
the optimal-control problem (2.24)-(2.25), whose adjoint final conditions are
(2.31) and whose state trajectory is the quintic (2.30).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

_E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class FlatReference:
    """Reference for the flat output r_q and its derivatives.

    Attributes
    ----------
    position, velocity, acceleration, jerk, snap : ndarray
        m, m/s, m/s^2, m/s^3, m/s^4; world frame ENU; shape (3,) for a scalar
        time or (N, 3) for N times.
    """

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    jerk: NDArray[np.float64]
    snap: NDArray[np.float64]


@dataclass(frozen=True)
class Segment:
    """One rest-to-rest minimum-jerk segment.

    Attributes
    ----------
    t_start : float
        Start time, s.
    duration : float
        t_f of (2.25), s, > 0.
    p_start, p_end : ndarray
        Start and end positions, m, ENU, shape (3,).
    """

    t_start: float
    duration: float
    p_start: NDArray[np.float64]
    p_end: NDArray[np.float64]


@dataclass(frozen=True)
class LiftTrajectory:
    """Piecewise minimum-jerk trajectory; the reference holds between segments.

    Attributes
    ----------
    segments : tuple of Segment
        Ordered, non-overlapping, each starting where the previous one ended.
    """

    segments: tuple[Segment, ...]

    @property
    def t_end(self) -> float:
        """Time the last segment ends, s."""
        last = self.segments[-1]
        return last.t_start + last.duration


def adjoint_final_conditions(x0: ArrayLike, xf: ArrayLike, tf: float) -> NDArray[np.float64]:
    """Final adjoint vector lambda(t_f) of the minimum-jerk problem, (2.31).

    Parameters
    ----------
    x0, xf : array_like
        Start and end values of one coordinate, m; any broadcastable shape S.
    tf : float
        Segment duration, s.

    Returns
    -------
    ndarray
        Shape S + (3,): [lambda_1f, lambda_2f, lambda_3f].
    """
    a = np.array(
        [
            [-tf**2 / 40.0, -tf / 16.0, -1.0 / 12.0],
            [-tf**2 / 16.0, -tf / 6.0, -1.0 / 4.0],
            [-tf**2 / 12.0, -tf / 4.0, -1.0 / 2.0],
        ]
    )
    dx = (np.asarray(xf, dtype=float) - np.asarray(x0, dtype=float)) / tf**3
    rhs = np.stack([dx, np.zeros_like(dx), np.zeros_like(dx)], axis=-1)
    return np.linalg.solve(a, rhs[..., None])[..., 0]


def segment_coefficients(seg: Segment) -> NDArray[np.float64]:
    """Monomial coefficients of (2.30) for each axis of a segment.

    Returns
    -------
    ndarray
        Shape (6, 3): row i multiplies tau**i, tau = t - t_start in s.
    """
    return _coefficients(seg.duration, tuple(seg.p_start.tolist()), tuple(seg.p_end.tolist()))[0]


@functools.lru_cache(maxsize=64)
def _coefficients(tf: float, p_start: tuple, p_end: tuple) -> tuple[NDArray[np.float64], ...]:
    """Memoised :func:`segment_coefficients` (read-only) and the derivative table.

    The table, shape (6, 5, 3), holds in row i the tau**i coefficients of the value and
    its first four derivatives (zero-padded), for one Horner pass over all five.
    """
    coeffs = _monomial_coefficients(tf, np.array(p_start), np.array(p_end))
    table = np.zeros((6, 5, 3))
    c = coeffs
    for order in range(5):
        table[:c.shape[0], order] = c
        c = c[1:] * np.arange(1, c.shape[0])[:, None]
    coeffs.flags.writeable = False
    table.flags.writeable = False
    return coeffs, table


def _monomial_coefficients(tf: float, p_start: NDArray[np.float64], p_end: NDArray[np.float64]
                           ) -> NDArray[np.float64]:
    seg = Segment(0.0, tf, p_start, p_end)
    lam = adjoint_final_conditions(seg.p_start, seg.p_end, tf)  # (3, 3)
    l1, l2, l3 = lam[:, 0], lam[:, 1], lam[:, 2]
    k = l1 * tf**2 + 2.0 * l2 * tf + 2.0 * l3
    coeffs = np.zeros((6, 3))
    coeffs[0] = seg.p_start
    coeffs[3] = -k / 24.0
    coeffs[4] = (l1 * tf + l2) / 48.0
    coeffs[5] = -l1 / 240.0
    return coeffs


def evaluate(traj: LiftTrajectory, t: ArrayLike) -> FlatReference:
    """Reference position and derivatives at time(s) t, (2.30).

    Before the first segment and after the last one, and during rests between
    segments, the reference holds the nearest end point at rest.

    Parameters
    ----------
    traj : LiftTrajectory
    t : array_like
        Time, s; scalar or shape (N,).
    """
    if np.ndim(t) == 0:
        return FlatReference(*_derivatives_at(traj, float(t)))
    rows = [_derivatives_at(traj, ti) for ti in np.asarray(t, dtype=float).ravel().tolist()]
    return FlatReference(*np.stack(rows, axis=1))


def _derivatives_at(traj: LiftTrajectory, t: float) -> NDArray[np.float64]:
    """Value and first four derivatives of the reference at time t, shape (5, 3)."""
    hold = traj.segments[0].p_start
    for seg in traj.segments:
        tau = t - seg.t_start
        if tau < 0.0:
            break
        if tau < seg.duration:
            table = _coefficients(seg.duration, tuple(seg.p_start.tolist()), tuple(seg.p_end.tolist()))[1]
            return np.polynomial.polynomial.polyval(tau, table)   # Horner over all five
        hold = seg.p_end
    out = np.zeros((5, 3))
    out[0] = hold
    return out


def pull_point(r_l0: ArrayLike, cable_length: float) -> NDArray[np.float64]:
    """Via point r_pull = r_l0 + l z_W right above the load, (2.8).

    On it the cable is exactly taut and vertical, so guard (2.10) triggers
    there and the thrust acts straight up on the load.
    """
    return np.asarray(r_l0, dtype=float) + cable_length * _E3


def final_point(r_l0: ArrayLike, height: float, cable_length: float) -> NDArray[np.float64]:
    """Final quadrotor position r_qf = r_lf + l e3 with r_lf = r_l0 + h z_W, (2.7), (2.23)."""
    return np.asarray(r_l0, dtype=float) + (height + cable_length) * _E3


def lift_trajectory(
    r_q0: ArrayLike,
    r_l0: ArrayLike,
    cable_length: float,
    height: float,
    durations: tuple[float, ...],
    rest: float = 0.0,
    t0: float = 0.0,
) -> LiftTrajectory:
    """Lift reference through r_q0 -> r_pull -> r_qf, Sec. 2.4.1 and 2.6.3.

    Parameters
    ----------
    r_q0, r_l0 : array_like
        Initial quadrotor and load positions, m, ENU, shape (3,); must satisfy (2.6).
    cable_length : float
        l, m.
    height : float
        h, m, (2.7).
    durations : tuple of float
        Two durations (r_q0 -> r_pull, r_pull -> r_qf) for the via-point
        trajectory, or one duration for the direct r_q0 -> r_qf trajectory
        (Experiment 3), s.
    rest : float
        Hold time at r_pull between the two segments, s.
    t0 : float
        Start time, s.

    Raises
    ------
    ValueError
        If (2.6) fails or durations are not positive.
    """
    r_q0 = np.asarray(r_q0, dtype=float)
    r_l0 = np.asarray(r_l0, dtype=float)
    if not np.linalg.norm(r_q0 - r_l0) < cable_length:
        raise ValueError("initial condition (2.6) violated: |r_q0 - r_l0| must be < cable length")
    if any(d <= 0.0 for d in durations) or rest < 0.0:
        raise ValueError("segment durations must be > 0 and rest >= 0")
    r_qf = final_point(r_l0, height, cable_length)
    if len(durations) == 1:
        return LiftTrajectory((Segment(t0, durations[0], r_q0, r_qf),))
    if len(durations) != 2:
        raise ValueError("durations must have one or two entries")
    r_pull = pull_point(r_l0, cable_length)
    first = Segment(t0, durations[0], r_q0, r_pull)
    second = Segment(t0 + durations[0] + rest, durations[1], r_pull, r_qf)
    return LiftTrajectory((first, second))


def retime_last_segment(traj: LiftTrajectory, t_start: float) -> LiftTrajectory:
    """Start the last segment at t_start (no earlier than the previous end).

    Implements the event-triggered schedule of Sec. 2.5.2: hold the last point
    of the first segment until guard (2.16) holds, then run the second one.
    """
    last = traj.segments[-1]
    earliest = traj.segments[-2].t_start + traj.segments[-2].duration if len(traj.segments) > 1 else -np.inf
    start = max(float(t_start), float(earliest))
    return LiftTrajectory(traj.segments[:-1] + (Segment(start, last.duration, last.p_start, last.p_end),))
