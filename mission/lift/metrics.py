"""Figures of merit of a lift run (Sec. 2.6.3), from the mission's log: pure functions.

The errors are the dissertation's: e_rq = r_q_ref - r_q, e_vq = v_q_ref - v_q and
e_rl = r_lf - r_l with r_lf = r_l0 + h e3 (the load's goal, h above its rest).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bridge.records import column_names, row_getter
from mission.lift.client import Phase
from mission.lift.modes import LiftMode
from mission.lift.record import LiftRecord

LIFT_BAND_M = 0.05   # "lifted": load within 5 cm of h ...
LIFT_HOLD_S = 2.0    # ... and staying there 2 s (issue 4)


@dataclass(frozen=True)
class LiftSeries:
    """The maneuver part of a log as arrays (rows of the LIFT phase).

    Attributes
    ----------
    t : ndarray
        Sim time, s, shape (N,).
    mode : ndarray
        LiftMode values, shape (N,).
    r_q, v_q, r_ref, v_ref, r_l : ndarray
        m, m/s, ENU, shape (N, 3).
    mass : ndarray
        Estimated system mass, kg, shape (N,); NaN where the mission runs no estimator.
    thrust : ndarray
        Commanded thrust, N, shape (N,).
    """

    t: NDArray[np.float64]
    mode: NDArray[np.int64]
    r_q: NDArray[np.float64]
    v_q: NDArray[np.float64]
    r_ref: NDArray[np.float64]
    v_ref: NDArray[np.float64]
    r_l: NDArray[np.float64]
    mass: NDArray[np.float64]
    thrust: NDArray[np.float64]


_COLUMNS = column_names(LiftRecord)
_VALUES = row_getter(LiftRecord)


def lift_series(rows: Sequence[LiftRecord]) -> LiftSeries:
    """The LIFT-phase rows' columns (by their names in :class:`LiftRecord`) as arrays."""
    table = np.array([_VALUES(r) for r in rows if r.phase == Phase.LIFT], dtype=float).reshape(-1, len(_COLUMNS))

    def columns(*names: str) -> NDArray[np.float64]:
        return table[:, [_COLUMNS.index(n) for n in names]]

    return LiftSeries(
        columns("t_s")[:, 0], columns("mode")[:, 0].astype(np.int64),
        columns("x_m", "y_m", "z_m"), columns("vx_mps", "vy_mps", "vz_mps"),
        columns("x_ref_m", "y_ref_m", "z_ref_m"), columns("vx_ref_mps", "vy_ref_mps", "vz_ref_mps"),
        columns("load_x_m", "load_y_m", "load_z_m"), columns("mass_estimate_kg")[:, 0],
        columns("thrust_cmd_n")[:, 0],
    )


def first_time(s: LiftSeries, mode: LiftMode) -> float | None:
    """Sim time of the first step in ``mode``, s (first firing of its guard)."""
    hit = np.flatnonzero(s.mode == int(mode))
    return float(s.t[hit[0]]) if hit.size else None


def lifted_since(s: LiftSeries, z_goal: float, hold_s: float = LIFT_HOLD_S, band: float = LIFT_BAND_M) -> float | None:
    """Sim time of the start of the final stretch with |z_l - z_goal| < band, s, if it lasts
    >= hold_s; else None."""
    inside = np.abs(s.r_l[:, 2] - z_goal) < band
    if not inside.size or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    start = s.t[outside[-1] + 1] if outside.size else s.t[0]
    return float(start) if s.t[-1] - start >= hold_s - 1e-9 else None


def collision_impulse(s: LiftSeries, cable_length: float, quad_mass: float, load_mass: float) -> float | None:
    """Impulse delta of the cable collision (2.14), N s, from the mission's log.

    |delta| = m_q m_l / (m_q + m_l) v_q . mu with the quadrotor velocity along the cable
    at the last step before ||r_q - r_l|| first reaches l (within 1 mm); None if it never does.
    """
    d = s.r_q - s.r_l
    dist = np.linalg.norm(d, axis=1)
    hit = np.flatnonzero(dist >= cable_length - 1e-3)
    if not hit.size or hit[0] == 0:
        return None
    i = hit[0] - 1
    speed = max(0.0, float(np.dot(s.v_q[i], d[i] / dist[i])))
    return quad_mass * load_mass / (quad_mass + load_mass) * speed


def summarize(s: LiftSeries, r_l0: NDArray[np.float64], height: float, cable_length: float | None = None,
              masses: tuple[float, float] | None = None, start_s: float | None = None) -> dict:
    """The mission's section of summary.json (issue 4), rounded to 1e-6.

    Every ``t_*_s`` is a sim time; ``*_after_start_s`` and ``maneuver_duration_s`` are sim
    time minus ``start_s``, the manoeuvre's start (default: the first row's sim time). With
    ``cable_length`` and the nominal ``masses`` (m_q, m_l) it also gives the cable collision
    impulse (2.14), ``cable_impulse_n_s``.
    """
    r_lf = np.asarray(r_l0, float) + np.array([0.0, 0.0, height])
    t_pull, t_raise = first_time(s, LiftMode.PULL), first_time(s, LiftMode.RAISE)
    e_r, e_v = s.r_ref - s.r_q, s.v_ref - s.v_q
    e_l = r_lf - s.r_l
    swing = e_l[s.t >= t_raise][:, :2] if t_raise is not None else np.zeros((0, 2))
    since = lifted_since(s, r_lf[2])
    start = start_s if start_s is not None else float(s.t[0]) if s.t.size else 0.0

    def r(x):
        return None if x is None else [round(float(v), 6) for v in np.atleast_1d(x)]

    def at(t):
        return None if t is None else round(t, 6)

    def after_start(t):
        return None if t is None else round(t - start, 6)

    out = {
        "t_pull_s": at(t_pull),
        "t_raise_s": at(t_raise),
        "pull_after_start_s": after_start(t_pull),
        "raise_after_start_s": after_start(t_raise),
        "mode_switches": int(np.count_nonzero(np.diff(s.mode))) if s.mode.size else 0,
        "max_quad_pos_error_m": r(np.abs(e_r).max(axis=0)) if s.t.size else None,
        "max_quad_vel_error_mps": r(np.abs(e_v).max(axis=0)) if s.t.size else None,
        "final_load_error_m": r(e_l[-1]) if s.t.size else None,
        "max_load_swing_m": r(np.abs(swing).max(axis=0)) if swing.size else [0.0, 0.0],
        "estimated_mass_kg": round(float(s.mass[-1]), 6) if s.t.size else None,
        "lifted": since is not None,
        "t_lifted_s": at(since),
        "lifted_after_start_s": after_start(since),
        "maneuver_duration_s": after_start(float(s.t[-1])) if s.t.size else 0.0,
    }
    if cable_length is not None and masses is not None and s.t.size:
        delta = collision_impulse(s, cable_length, *masses)
        out["cable_impulse_n_s"] = None if delta is None else round(delta, 6)
    if s.t.size and np.isnan(s.mass).all():
        del out["estimated_mass_kg"]  # the mission used no estimate: nothing to report
    return out
