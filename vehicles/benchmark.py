"""Cost of one 0.01 s bus step (10 physics substeps) for N quadrotors.

Run ``python -m vehicles.benchmark``; prints the best-of-repeats wall time per bus step and
the real-time factor (bus step / cost) for 1, 10 and 50 vehicles, without and with a
cable-suspended load in Raise.
"""

from __future__ import annotations

import logging
import sys
import time

import numpy as np

from vehicles import load as load_model
from vehicles import quadrotor
from vehicles.params import load_load_params, load_quadrotor_params

logger = logging.getLogger(__name__)


def _batch(n: int, with_load: bool):
    params, load_params = load_quadrotor_params(), load_load_params()
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n)
    pos[:, 2] = 3.0
    total = params.mass_kg + (load_params.mass_kg if with_load else 0.0)
    load = None
    if with_load:
        load = load_model.initial_load_state(load_params, pos, pos - [0.0, 0.0, load_params.cable_length_m])
    state = quadrotor.initial_state(params, pos, rotor_thrust_n=total * params.gravity_m_s2 / 4, load=load)
    cmd = quadrotor.AttitudeCommand(np.full(n, 0.05), np.full(n, -0.03), np.full(n, 0.1),
                                    np.full(n, total * params.gravity_m_s2))
    return params, load_params, state, cmd


def measure(n: int, with_load: bool, steps: int = 100, repeats: int = 5, dt_s: float = 0.01) -> float:
    """Best-of-``repeats`` mean wall time of one bus step, s."""
    params, load_params, state, cmd = _batch(n, with_load)
    best = np.inf
    for _ in range(repeats):
        s = state
        t0 = time.perf_counter()
        for _ in range(steps):
            s = quadrotor.step(params, s, cmd, dt_s, None, load_params)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def main(argv: list[str] | None = None) -> int:
    """Print the cost table."""
    del argv
    print("vehicles  load   ms/step  real-time factor (0.01 s step)")
    for with_load in (False, True):
        for n in (1, 10, 50):
            cost = measure(n, with_load)
            print(f"{n:8d}  {'yes' if with_load else 'no ':5s} {cost * 1e3:8.3f}  {0.01 / cost:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
