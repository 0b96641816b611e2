"""Random tasks and fleets of Sec. 5.4, (5.22).

Readings (docs/coalition.md, "Decisions"):

* **epsilon is the probability of a zero entry.** (5.22) prints "0 with probability
  1 - epsilon"; the text right after ("as epsilon approaches 1 ... more and more elements
  of W^A are zero", "no coalition exists when epsilon > 0.8") and Fig. 5.4 (c, w and H
  against epsilon) need the reverse. We follow the text and the figure: W(i, j) = 0 with
  probability epsilon.
* **Integers.** w^tau_j is drawn uniformly from the integers gamma..Gamma and a non-zero
  W(i, j) from the integers 1..w^tau_j ("rand. num. in [1 w^tau_j]", MATLAB's ``randi``).
* **(5.10) is not guaranteed by (5.22)**: a row can draw W(i, j) = w^tau_j in every column
  (probability ((1 - epsilon) / w^tau_j)^M per row). The generator redraws such a row
  until it lacks something, and counts the redraws (``redrawn``). (5.9) holds by
  construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.coalition.model import Problem


@dataclass(frozen=True)
class Instance:
    """One random trial: the problem and how many rows were redrawn for (5.10)."""

    problem: Problem
    redrawn: int


def random_instance(rng: np.random.Generator, n_agents: int = 20, n_resources: int = 5, epsilon: float = 0.5,
                    gamma: int = 5, big_gamma: int = 50) -> Instance:
    """A task with gamma <= w^tau_j <= Gamma and a capability matrix by (5.22), epsilon = P(zero)."""
    if not 0 <= epsilon <= 1:
        raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
    if not 1 <= gamma <= big_gamma:
        raise ValueError(f"need 1 <= gamma <= Gamma, got {gamma}, {big_gamma}")
    w = rng.integers(gamma, big_gamma, size=n_resources, endpoint=True)
    if epsilon == 0 and np.all(w == 1):
        raise ValueError("with epsilon = 0 and every requirement 1, every agent covers the task alone (5.10)")
    W = np.zeros((n_agents, n_resources), dtype=np.int64)
    redrawn = 0
    for i in range(n_agents):
        while True:
            nonzero = rng.random(n_resources) >= epsilon
            values = rng.integers(1, w, endpoint=True)
            row = np.where(nonzero, values, 0)
            if np.any(row < w):
                break
            redrawn += 1
        W[i] = row
    return Instance(Problem(w.astype(float), W.astype(float)), redrawn)
