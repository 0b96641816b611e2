"""Random start geometry of the second set of Sec. 4.3.4 (``datamule-sweep``).

"We randomly generate 100 initial positions for the quadrotor and the sensor ... a
workspace area of 40 x 40 x 20 m with the quadrotor initial height between 5 and 20 m ...
the initial quadrotor-sensor relative distance to 25 m." The text gives no distribution;
ours (decision 6 of docs/datamule.md, Part B): height h ~ U(5, 20) m, quadrotor x-y uniform
in the 40 x 40 m square, bearing to the sensor uniform, redrawn until the sensor (on the
ground, at horizontal distance sqrt(25^2 - h^2)) lies in the square too.

The open environment has no obstacles and the wind is uniform, so only the relative
geometry matters: the draw is translated so that the quadrotor starts above its pad.
Both the mule mission (its start height) and the sensor (its position) need the same
draw, so it comes from one generator seeded from the scenario seed and the stream name
``datamule-placement`` (bridge.participant.participant_seed), not from a participant's
own stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bridge.participant import participant_seed

STREAM = "datamule-placement"


@dataclass(frozen=True)
class Placement:
    """One trial's geometry, m, ENU.

    Attributes
    ----------
    start : ndarray
        Quadrotor start of the search (above the pad), shape (3,).
    sensor : ndarray
        Sensor node, on the ground, shape (3,).
    """

    start: NDArray[np.float64]
    sensor: NDArray[np.float64]


def draw_placement(seed: int, pad: ArrayLike, side_m: float = 40.0, heights_m: tuple[float, float] = (5.0, 20.0),
                   distance_m: float = 25.0) -> Placement:
    """The trial's start and sensor for ``seed`` (module docstring), translated to ``pad``."""
    rng = np.random.default_rng(participant_seed(seed, STREAM))
    h = float(rng.uniform(*heights_m))
    r = math.sqrt(distance_m**2 - h**2)
    while True:
        q = rng.uniform(0.0, side_m, 2)
        bearing = rng.uniform(-math.pi, math.pi)
        s = q + r * np.array([math.cos(bearing), math.sin(bearing)])
        if np.all((s >= 0.0) & (s <= side_m)):
            break
    pad = np.asarray(pad, dtype=float)
    start = np.array([pad[0], pad[1], h])
    sensor = np.array([pad[0] + s[0] - q[0], pad[1] + s[1] - q[1], 0.0])
    return Placement(start, sensor)
