"""The data mule's controller, Sec. 4.3.2, (4.39)-(4.42), and the thrust map it needs on a real vehicle.

(4.39) a = k_a u_v - r_dot; (4.40) roll and pitch references from a at the initial yaw;
(4.41) M = -K_R e_R - K_Omega Omega; (4.42) F = m_q (g + k_v a_z) (the printed
F = -m_q (g + k_v a_z) points the thrust down: sign error, decision 1 of
docs/datamule.md, Part B). Table 4.4: k_a = 0.85, k_v = 0.01, K_R = 0.25 I, K_Omega = 0.17 I.

Mapping onto the vehicle (decision 3): the FCU's offboard rate mode applies
M = Omega x J Omega - K_Omega_fcu (Omega - Omega_cmd) at 1 kHz with its gyro. With the
FCU's rate gain set to Table 4.4's K_Omega (the scenario's ``physics.k_omega``) and

    Omega_cmd = -K_Omega^-1 K_R e_R,

the moment is (4.41) plus the gyroscopic feed-forward. e_R is the z-x-y Euler error of
(4.41) from the mocap attitude, evaluated every bus step.

(4.42) in newtons needs the thrust per normalised command, which on the ``lab`` vehicle
is off by its thrust-map error and falls with battery sag. With k_v = 0.01 the vertical
loop has a 100 s time constant, so a relative thrust error delta drives the mule at
g delta / k_v (0.3 % -> 3 m/s): :class:`HoverThrustEstimator` tracks it from the thrust
commanded and the vertical acceleration seen by mocap (as PX4's hover-thrust estimator),
so that the vehicle flies (4.38) with the thrust (4.42) asks for (decision 4).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bridge.geometry import euler_zxy_from_rotation, wrap_pi


@dataclass(frozen=True)
class MuleGains:
    """Gains of (4.39)-(4.42), Table 4.4.

    Attributes
    ----------
    k_a : float
        Speed along u_v, m/s (4.39).
    k_v : float
        Vertical gain of the thrust (4.42), 1/s.
    k_r, k_omega : float
        K_R, N m/rad, and K_Omega, N m s/rad, of (4.41) (diagonal, equal on every axis).
    max_tilt_rad : float
        Clip of the roll and pitch references (not in the text; |a| <= 2 k_a keeps them
        below 0.18 rad, so it never acts in normal flight).
    """

    k_a: float = 0.85
    k_v: float = 0.01
    k_r: float = 0.25
    k_omega: float = 0.17
    max_tilt_rad: float = 0.5


def reference_attitude(a: ArrayLike, yaw_ref: float, gravity: float) -> tuple[float, float]:
    """(4.40): roll alpha* and pitch beta*, rad, from a = [a_x, a_y, a_z] at yaw gamma*."""
    ax, ay = float(a[0]), float(a[1])
    s, c = math.sin(yaw_ref), math.cos(yaw_ref)
    return (ax * s - ay * c) / gravity, (ax * c + ay * s) / gravity


@dataclass(frozen=True)
class MuleCommand:
    """One step of (4.39)-(4.42).

    Attributes
    ----------
    a : ndarray
        (4.39), m/s, world ENU, shape (3,).
    roll_ref, pitch_ref : float
        alpha*, beta* of (4.40), rad.
    e_r : ndarray
        e_R of (4.41), rad, shape (3,).
    body_rate : ndarray
        Omega_cmd = -K_Omega^-1 K_R e_R, rad/s, body FLU, shape (3,).
    specific_thrust : float
        F / m_q of (4.42), m/s^2.
    """

    a: NDArray[np.float64]
    roll_ref: float
    pitch_ref: float
    e_r: NDArray[np.float64]
    body_rate: NDArray[np.float64]
    specific_thrust: float


def mule_command(v: ArrayLike, velocity: ArrayLike, rotation: ArrayLike, yaw_ref: float,
                 gains: MuleGains, gravity: float = 9.81) -> MuleCommand:
    """(4.39)-(4.42) for the desired direction ``v`` (world, any length; zero: hover).

    Parameters
    ----------
    v : array_like
        Desired direction, world ENU, shape (3,).
    velocity : array_like
        r_dot, m/s, world ENU, shape (3,).
    rotation : array_like
        R, body (FLU) to world (ENU), shape (3, 3).
    yaw_ref : float
        gamma* = gamma_o, the yaw held, rad.
    """
    v = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(v))
    u_v = v / norm if norm > 0.0 else np.zeros(3)
    a = gains.k_a * u_v - np.asarray(velocity, dtype=float)                   # (4.39)
    roll_ref, pitch_ref = reference_attitude(a, yaw_ref, gravity)             # (4.40)
    tilt = gains.max_tilt_rad
    roll_ref, pitch_ref = min(max(roll_ref, -tilt), tilt), min(max(pitch_ref, -tilt), tilt)
    alpha, beta, gamma = euler_zxy_from_rotation(rotation)   # roll, pitch, yaw of Sec. 4.3.2
    e_r = np.array([alpha - roll_ref, beta - pitch_ref, wrap_pi(gamma - yaw_ref)])
    body_rate = -(gains.k_r / gains.k_omega) * e_r                            # (4.41) via the rate loop
    specific = gravity + gains.k_v * float(a[2])                              # (4.42), sign fixed
    return MuleCommand(a, roll_ref, pitch_ref, e_r, body_rate, specific)


class HoverThrustEstimator:
    """Acceleration per unit of normalised thrust, k = a_thrust / u, m/s^2 (module docstring).

    Model: z_ddot + g = k u cos(tilt) with cos(tilt) = R_33. Recursive least squares with
    exponential forgetting (time constant ``tau_s``) on (h, y) = (u R_33, z_ddot + g), the
    command delayed by ``delay_steps`` to line it up with the mocap acceleration (bus,
    command latency, mocap latency, FIR delay). Only airborne samples are used.

    Parameters
    ----------
    k0 : float
        Prior k, m/s^2 (from the nominal hover thrust).
    tau_s, dt_s : float
        Forgetting time constant and sample time, s.
    delay_steps : int
        Samples between a command and the acceleration it causes in the measurement.
    """

    def __init__(self, k0: float, tau_s: float, dt_s: float, delay_steps: int = 5,
                 gravity: float = 9.81) -> None:
        self.lam = math.exp(-dt_s / tau_s)
        self.k = float(k0)
        h0 = gravity / self.k  # the prior weighs as tau_s of hover at the nominal thrust
        weight = 1.0 / (1.0 - self.lam)
        self._s_hh = weight * h0 * h0
        self._s_hy = self._s_hh * self.k
        self._pending: deque[float] = deque(maxlen=delay_steps + 1)
        self.updates = 0

    def command(self, u: float, cos_tilt: float) -> None:
        """Record this step's normalised thrust and the tilt it acts at."""
        self._pending.append(u * cos_tilt)

    def update(self, accel_z: float, gravity: float = 9.81) -> float:
        """One airborne sample of the vertical acceleration, m/s^2; returns k."""
        if len(self._pending) < self._pending.maxlen:
            return self.k
        h = self._pending[0]
        y = accel_z + gravity
        lam = self.lam
        self._s_hh = lam * self._s_hh + h * h
        self._s_hy = lam * self._s_hy + h * y
        self.k = self._s_hy / self._s_hh
        self.updates += 1
        return self.k

    def normalised(self, specific_thrust: float) -> float:
        """The command u in [0, 1] giving ``specific_thrust`` (F / m_q, m/s^2)."""
        return min(max(specific_thrust / self.k, 0.0), 1.0)
