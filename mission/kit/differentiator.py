"""Velocity and acceleration of a body from its motion-capture positions (Sec. 2.6.2).

The dissertation's experiments saw only the Vicon poses: the User Interface obtained the
velocities by numeric differentiation and the Quadrotor Interface low-passed them with a
fifth-order FIR filter before the controller (Sec. 2.6.2). :class:`MocapDifferentiator`
does the same for one body at the mocap rate:

    v_k = FIR[(r_k - r_{k-1}) / (t_k - t_{k-1})],    a_k = FIR[(v_k - v_{k-1}) / (t_k - t_{k-1})],

with FIR the 6-tap moving average (order 5, unit DC gain, linear phase, 2.5 samples of
delay). The dissertation does not give its coefficients; the moving average is the
fifth-order FIR with the strongest white-noise reduction (variance / 6) and, on backward
differences, telescopes to (r_k - r_{k-6}) / (6 dt). It updates only on a new sample
(a repeated stamp returns the previous estimate).
"""

from __future__ import annotations

import collections

import numpy as np
from numpy.typing import ArrayLike, NDArray

FIFTH_ORDER_TAPS = 6


class MovingAverage:
    """An n-tap moving-average FIR over vectors (shorter while it fills)."""

    def __init__(self, taps: int = FIFTH_ORDER_TAPS) -> None:
        if taps < 1:
            raise ValueError(f"taps must be >= 1, got {taps}")
        self._window: collections.deque[NDArray[np.float64]] = collections.deque(maxlen=taps)

    def __call__(self, value: NDArray[np.float64]) -> NDArray[np.float64]:
        self._window.append(value)
        # np.mean's arithmetic (the same bits), without its slow conversion of a deque
        return np.array(self._window).sum(axis=0) / len(self._window)


class MocapDifferentiator:
    """Velocity and acceleration of one body from its mocap positions (module docstring).

    Parameters
    ----------
    taps : int
        FIR length (6: fifth order, Sec. 2.6.2).
    """

    def __init__(self, taps: int = FIFTH_ORDER_TAPS) -> None:
        self._velocity_fir = MovingAverage(taps)
        self._acceleration_fir = MovingAverage(taps)
        self._last_t_us: int | None = None
        self._last_position: NDArray[np.float64] | None = None
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)
        self.samples = 0

    def update(self, t_us: int, position: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Take the sample of ``position`` (m) true at ``t_us``; return (velocity, acceleration).

        The first sample gives zeros (a body at rest); a sample with the stamp of the
        previous one changes nothing.
        """
        position = np.asarray(position, dtype=float)
        if self._last_t_us is not None and t_us <= self._last_t_us:
            return self.velocity, self.acceleration
        if self._last_t_us is not None:
            dt = (t_us - self._last_t_us) * 1e-6
            velocity = self._velocity_fir((position - self._last_position) / dt)
            self.acceleration = self._acceleration_fir((velocity - self.velocity) / dt)
            self.velocity = velocity
        self._last_t_us, self._last_position = t_us, position
        self.samples += 1
        return self.velocity, self.acceleration
