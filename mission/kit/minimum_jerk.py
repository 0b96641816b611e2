"""Minimum-jerk moves, (2.24)-(2.31).

The move of one coordinate from rest at ``z0`` to rest at ``z1`` in ``duration_s`` that
minimises the integral of the squared jerk (2.25) under the triple integrator (2.24) is
the quintic of (2.30), written here in normalised time tau = t / t_f:

    z(t) = z0 + (z1 - z0) (10 tau^3 - 15 tau^4 + 6 tau^5),

with its first and second derivatives; before the start and after the end the move
rests at its end points (tau clipped to [0, 1]). Applied per coordinate and per segment
it is the reference r_q^ref, v_q^ref, a_q^ref of Sec. 2.4.3.
"""

from __future__ import annotations


def minimum_jerk(z0: float, z1: float, duration_s: float, t_s: float) -> tuple[float, float, float]:
    """Position, velocity and acceleration of the minimum-jerk move z0 -> z1 at ``t_s``.

    Parameters
    ----------
    z0, z1 : float
        Start and end of the move (any unit u).
    duration_s : float
        t_f of (2.25), s (> 0).
    t_s : float
        Time since the start of the move, s.

    Returns
    -------
    tuple of float
        (z, dz/dt, d2z/dt2) in u, u/s, u/s^2.
    """
    tau = min(max(t_s / duration_s, 0.0), 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration_s
    dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration_s**2
    return z0 + (z1 - z0) * s, (z1 - z0) * ds, (z1 - z0) * dds
