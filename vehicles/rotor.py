"""Rotor geometry, mixer and first-order rotor lag with saturation.

Rotor order and spin (body frame x forward, y left, z up):

* ``plus`` (AscTec Hummingbird): 0 front (+x), 1 left (+y), 2 rear (-x), 3 right (-y);
  front and rear spin clockwise seen from above, left and right counter-clockwise.
* ``x``: 0 front-left, 1 rear-left, 2 rear-right, 3 front-right at 45 deg;
  front-left and rear-right spin clockwise.

A rotor spinning clockwise (seen from above) pushes the body counter-clockwise, a yaw
moment of +c f_i about z_B with c = k_M / k_F.
"""

from __future__ import annotations

import math

import numpy as np

from vehicles.params import QuadrotorParams


def rotor_layout(params: QuadrotorParams) -> tuple[np.ndarray, np.ndarray]:
    """Rotor positions (4, 2) in m (body x, y) and spin signs (4,) (+1 clockwise)."""
    arm = params.arm_length_m
    if params.configuration == "plus":
        xy = np.array([[arm, 0.0], [0.0, arm], [-arm, 0.0], [0.0, -arm]])
    else:
        d = arm / math.sqrt(2.0)
        xy = np.array([[d, d], [-d, d], [-d, -d], [d, -d]])
    return xy, np.array([1.0, -1.0, 1.0, -1.0])


def allocation_matrix(params: QuadrotorParams) -> np.ndarray:
    """Map rotor thrusts (4,) N to [F, M_x, M_y, M_z] (4,), N and N m: shape (4, 4).

    F = sum f_i; M = sum r_i x (f_i z_B) + c s_i f_i z_B, the thrust F and moment M of (2.3).
    """
    xy, spin = rotor_layout(params)
    return np.vstack((np.ones(4), xy[:, 1], -xy[:, 0], params.drag_to_thrust_m * spin))


def mixer_matrix(params: QuadrotorParams) -> np.ndarray:
    """Inverse of :func:`allocation_matrix`: [F, M] (4,) -> rotor thrusts (4,), shape (4, 4)."""
    return np.linalg.inv(allocation_matrix(params))


def mix(mixer: np.ndarray, thrust_n: np.ndarray, moment_nm: np.ndarray,
        max_thrust_n: float) -> np.ndarray:
    """Rotor thrust commands (N, 4) N for collective thrust (N,) and body moments (N, 3).

    Each rotor command is saturated to [0, f_max]; the saturated set then realises the
    closest thrusts the rotors can give (no priority scheme, docs/vehicles.md).
    """
    wrench = np.concatenate((thrust_n[:, None], moment_nm), axis=1)
    return np.clip(wrench @ mixer.T, 0.0, max_thrust_n)


def lag_factor(params: QuadrotorParams, dt_s: float) -> float:
    """Exact zero-order-hold discretisation of the first-order lag: 1 - exp(-dt / tau)."""
    if params.rotor_time_constant_s <= 0.0:
        return 1.0
    return -math.expm1(-dt_s / params.rotor_time_constant_s)


def rotor_lag(thrust_n: np.ndarray, command_n: np.ndarray, factor: float) -> np.ndarray:
    """Advance rotor thrusts (N, 4) towards saturated commands (N, 4) by one substep.

    tau df/dt = f_cmd - f held over the substep; the result stays inside [0, f_max] since
    it is a convex combination of two points of that interval.
    """
    return thrust_n + factor * (command_n - thrust_n)


def rotor_speed_rpm(params: QuadrotorParams, thrust_n: np.ndarray) -> np.ndarray:
    """Rotor speeds (N, 4) rpm from thrusts via f = k_F w^2 (for telemetry only)."""
    return np.sqrt(np.maximum(thrust_n, 0.0) / params.thrust_coefficient_n_per_rpm2)
