"""Bounded-gain-forgetting least-squares estimator of the system mass, (2.41)-(2.45).

The regression a_q = W theta (2.42) has theta = [1/m~, f_x/m~, f_y/m~, f_z/m~].
The continuous law (2.43)-(2.45) is integrated exactly in information form over
one bus step dt:

    P^-1 <- exp(-gamma dt) P^-1 + W^T W dt,               (2.44)
    theta <- theta + P W^T (a_q - W theta) dt,            (2.43)
    gamma = gamma_0 (1 - ||P|| / k_0), clipped to >= 0,    (2.45)

which is recursive weighted least squares with a forgetting factor: P stays
symmetric positive definite for any dt, and ||P|| <= k_0 whenever
||P_0|| <= k_0 and gamma_0 dt <= 1 (x exp(c (1 - x)) <= 1 on (0, 1] for c <= 1).

The text prints (2.44) as dP/dt = -gamma P - P W^T W P; with -gamma P the gain
only shrinks and there is nothing to bound. The forgetting law it cites [74]
(Slotine and Li, (8.86)) is d(P^-1)/dt = -gamma P^-1 + W^T W, i.e.
dP/dt = +gamma P - P W^T W P, which is implemented here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class BgfParams:
    """Tuning of the BGF estimator.

    Attributes
    ----------
    gamma_0 : float
        Maximum forgetting rate, 1/s, (2.45).
    k_0 : float
        Bound on ||P|| (spectral norm), (2.45).
    p_0 : ndarray
        Diagonal of the initial gain P_0, shape (4,); ||P_0|| <= k_0.
    mass_bounds : tuple of float
        Range the reported mass is clipped to, kg.
    structure : str
        ``"full"``: theta = [1/m, f_x/m, f_y/m, f_z/m] as printed in (2.42).
        ``"known_gravity"``: the weight part of f_z is known (-m g), so the
        regression is a_q + g e3 = [F z_B, e_x, e_y] [1/m, f_x/m, f_y/m]; the
        first three entries of p_0 are used. See docs/lift.md.
    """

    gamma_0: float
    k_0: float
    p_0: NDArray[np.float64]
    mass_bounds: tuple[float, float] = (0.1, 5.0)
    structure: str = "full"

    def __post_init__(self) -> None:
        if self.structure not in ("full", "known_gravity"):
            raise ValueError(f"estimator structure must be 'full' or 'known_gravity', not {self.structure!r}")


@dataclass(frozen=True)
class BgfState:
    """Estimator state.

    Attributes
    ----------
    theta : ndarray
        Estimate of theta in (2.42), [1/kg, m/s^2, m/s^2, m/s^2], shape (4,).
    p : ndarray
        Gain matrix P, shape (4, 4), symmetric positive definite.
    """

    theta: NDArray[np.float64]
    p: NDArray[np.float64]


def initial_state(mass_guess: float, params: BgfParams, gravity: float = 9.81) -> BgfState:
    """Start from m~ = mass_guess, no lateral force and f_z = -m~ g (hover)."""
    p_0 = np.asarray(params.p_0, dtype=float)
    if params.structure == "known_gravity":
        return BgfState(np.array([1.0 / mass_guess, 0.0, 0.0]), np.diag(p_0[:3]))
    theta = np.array([1.0 / mass_guess, 0.0, 0.0, -gravity])
    return BgfState(theta, np.diag(p_0))


def reset_gain(state: BgfState, params: BgfParams) -> BgfState:
    """Keep theta, restore P = P_0: the mass has just jumped (Pull -> Raise)."""
    n = state.theta.size
    return BgfState(state.theta, np.diag(np.asarray(params.p_0, dtype=float)[:n]))


def restart_at(state: BgfState, mass: float, params: BgfParams) -> BgfState:
    """Estimate m~ = ``mass`` (kg) with P = P_0, keeping the force estimates.

    Used at lift-off: the thrust of the Pull mode was holding the whole system, so F / g
    is a better start for the jumped mass than the quadrotor-only estimate.
    """
    lo, hi = params.mass_bounds
    theta = state.theta.copy()
    theta[0] = 1.0 / min(max(float(mass), lo), hi)
    return reset_gain(BgfState(theta, state.p), params)


def regressor(thrust: float, rotation: ArrayLike) -> NDArray[np.float64]:
    """W of (2.42): [F z_B, I_3], shape (3, 4)."""
    w = np.zeros((3, 4))
    w[:, 0] = thrust * np.asarray(rotation, dtype=float)[:, 2]
    w[0, 1] = w[1, 2] = w[2, 3] = 1.0
    return w


def regression(thrust: float, rotation: ArrayLike, a_q: ArrayLike, params: BgfParams,
               gravity: float = 9.81) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Regressor W and measurement y with y = W theta, for ``params.structure``.

    ``"full"``: (2.42), W = [F z_B, I_3], y = a_q. ``"known_gravity"``:
    W = [F z_B, e_x, e_y], y = a_q + g e3 (the weight of (2.41) moved left).
    """
    w = regressor(thrust, rotation)
    a = np.asarray(a_q, dtype=float)
    if params.structure == "known_gravity":
        return w[:, :3], a + np.array([0.0, 0.0, gravity])
    return w, a


def forgetting_rate(p: ArrayLike, params: BgfParams) -> float:
    """gamma = gamma_0 (1 - ||P|| / k_0) of (2.45), clipped at zero."""
    # ||P|| of (2.45) is the spectral norm, the largest singular value
    norm = float(np.linalg.svd(np.asarray(p, dtype=float), compute_uv=False)[0])
    return max(0.0, params.gamma_0 * (1.0 - norm / params.k_0))


def bgf_step(
    state: BgfState, w: ArrayLike, a_q: ArrayLike, dt: float, params: BgfParams
) -> BgfState:
    """Advance the estimator by one step of length dt, (2.43)-(2.45).

    Parameters
    ----------
    state : BgfState
    w : array_like
        Regressor W at this step, shape (3, 4) (see :func:`regressor`).
    a_q : array_like
        Measured quadrotor acceleration, m/s^2, ENU, shape (3,).
    dt : float
        Step, s.
    params : BgfParams

    Returns
    -------
    BgfState
    """
    if params.gamma_0 * dt > 1.0:
        raise ValueError("gamma_0 * dt must be <= 1 for the gain bound k_0 to hold")
    w = np.asarray(w, dtype=float)
    gamma = forgetting_rate(state.p, params)
    info = np.exp(-gamma * dt) * np.linalg.inv(state.p) + w.T @ w * dt
    info = 0.5 * (info + info.T)
    p_new = np.linalg.inv(info)
    p_new = 0.5 * (p_new + p_new.T)
    error = np.asarray(a_q, dtype=float) - w @ state.theta  # e_pred = a_q - W theta
    # (2.43) prints -P W^T e_pred; with e_pred = a_q - W theta descent needs +.
    theta = state.theta + p_new @ w.T @ error * dt
    return BgfState(theta, p_new)


def mass_estimate(state: BgfState, params: BgfParams) -> float:
    """m~ = 1 / theta_1, clipped to params.mass_bounds, kg."""
    lo, hi = params.mass_bounds
    inv = state.theta[0]
    if inv <= 1.0 / hi:
        return hi
    return min(max(1.0 / float(inv), lo), hi)
