"""Virtual springs among the aerial relays, (3.26), and the initial deployment (Sec. 3.2.5).

The acceleration input of relay r_j is

    u_rj = k2 sum_{i in D_rj} (l_ij - mu_r) e_ij - k3 q_rj' - k4 (q_rj - q_ref),   (3.26)

with l_ij = ||q_i - q_rj|| and e_ij the unit vector from r_j to its neighbour i. The
relays fly at a fixed height (Sec. 3.2.4: "a safe height above the obstacles"), so (3.26)
acts in the horizontal plane: lengths and directions are taken in x-y, and the height is
held by the flight controller (:class:`mission.kit.flight.OffboardFlight`). In
3-D the spring to the base station (on the ground) would pull r1 down towards it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class SpringGains:
    """Gains of (3.26), Table 3.1.

    Attributes
    ----------
    k2 : spring constant, 1/s^2.
    k3 : damping, 1/s.
    k4 : pull towards q_ref, 1/s^2.
    mu_r : rest length of every spring, m.
    """

    k2: float = 5.75
    k3: float = 3.75
    k4: float = 2.5
    mu_r: float = 1.5


def spring_acceleration(q_r: ArrayLike, v_r: ArrayLike, neighbours: ArrayLike, q_ref: ArrayLike | None,
                        gains: SpringGains, k4: float | None = None) -> NDArray[np.float64]:
    """u_rj of (3.26), m/s^2, horizontal, shape (2,).

    Parameters
    ----------
    q_r, v_r : the relay's position, m, and velocity, m/s (x-y used), shape (2,) or (3,).
    neighbours : positions of the members of D_rj, m, shape (K, 2) or (K, 3).
    q_ref : reference position of the last term (x-y used); None drops the term.
    gains : k2, k3, k4, mu_r.
    k4 : replaces ``gains.k4`` (0 for r1 during the deployment, Sec. 3.2.5).
    """
    q = np.asarray(q_r, dtype=float)[:2]
    v = np.asarray(v_r, dtype=float)[:2]
    others = np.atleast_2d(np.asarray(neighbours, dtype=float))
    u = -gains.k3 * v
    if others.size:
        diff = others[:, :2] - q
        length = np.linalg.norm(diff, axis=1)
        safe = np.where(length > 1e-9, length, 1.0)  # coincident: no direction, no force
        e = diff / safe[:, None] * (length > 1e-9)[:, None]
        u = u + gains.k2 * ((length - gains.mu_r)[:, None] * e).sum(axis=0)
    if q_ref is not None:
        k = gains.k4 if k4 is None else k4
        u = u - k * (q - np.asarray(q_ref, dtype=float)[:2])
    return u


def spring_energy(positions: ArrayLike, pairs: list[tuple[int, int]], gains: SpringGains) -> float:
    """Potential energy of the spring mesh, 0.5 k2 sum (l - mu_r)^2 over each pair once, m^2/s^2."""
    p = np.asarray(positions, dtype=float)[:, :2]
    return float(sum(0.5 * gains.k2 * (np.linalg.norm(p[i] - p[j]) - gains.mu_r) ** 2 for i, j in pairs))
