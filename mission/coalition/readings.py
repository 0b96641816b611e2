"""Readings of (5.22) against the text's "no coalition exists when epsilon > 0.8" (Sec. 5.4).

    python -m mission.coalition.readings [--draws D] [--seed S]

For each candidate reading of the draw of Sec. 5.4 (M = 5 resources, N = 20 agents,
gamma = 5, Gamma = 50 unless the reading changes them) it prints the probability that a
coalition exists, i.e. that (5.14) holds, for epsilon = 0.1, 0.15, ..., 0.9, from ``D``
vectorised draws per point, and the probability of the text's outcome under that reading
with its ten trials per point: at least one feasible trial at 0.8 and none at 0.85 and 0.9.
The row of (5.10) redrawn by :func:`mission.coalition.generate.random_instance` is
ignored here (its probability is below 2e-4 per row); "as run" agrees with
``skyground coalition feasibility`` within the sampling error.
"""

from __future__ import annotations

import argparse

import numpy as np

from mission.coalition.sweep import frange

# name -> (probability of a zero entry as a function of epsilon, how a non-zero entry is
# drawn from w^tau_j, N, M)
READINGS = {
    "as run: P(0) = eps, integers 1..w_j": (lambda e: e, "integers", 20, 5),
    "as printed: P(0) = 1 - eps": (lambda e: 1 - e, "integers", 20, 5),
    "P(0) = eps, reals uniform in [1, w_j]": (lambda e: e, "reals", 20, 5),
    "P(0) = eps, w_j * rand (MATLAB), (0, w_j]": (lambda e: e, "times-rand", 20, 5),
    "P(0) = eps, floor(w_j * rand), 0..w_j - 1": (lambda e: e, "floor", 20, 5),
    "N and M swapped: N = 5 agents, M = 20 resources": (lambda e: e, "integers", 5, 20),
}
TEXT_TRIALS = 10  # "We conducted ten trials for each value of epsilon"


def feasible_fraction(rng: np.random.Generator, epsilon: float, draws: int, zero, values: str,
                      n_agents: int, n_resources: int, gamma: int = 5, big_gamma: int = 50) -> float:
    """The share of ``draws`` instances of one reading in which (5.14) holds."""
    if values == "reals":
        w = rng.uniform(gamma, big_gamma, size=(draws, 1, n_resources))
    else:
        w = rng.integers(gamma, big_gamma, size=(draws, 1, n_resources), endpoint=True).astype(float)
    u = rng.random((draws, n_agents, n_resources))
    amount = {"integers": np.floor(u * w) + 1, "reals": 1 + (w - 1) * u, "times-rand": w * u,
              "floor": np.floor(u * w)}[values]
    W = np.where(rng.random((draws, n_agents, n_resources)) >= zero(epsilon), amount, 0.0)
    return float(np.mean(np.all(W.sum(axis=1) >= w[:, 0, :], axis=1)))


def text_outcome_probability(fractions: dict[float, float]) -> float:
    """P(>= 1 of ten feasible at 0.8, none of ten at 0.85 and at 0.9)."""
    return ((1 - (1 - fractions[0.8]) ** TEXT_TRIALS) * (1 - fractions[0.85]) ** TEXT_TRIALS
            * (1 - fractions[0.9]) ** TEXT_TRIALS)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20000, help="instances per epsilon (default 20000)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    epsilons = frange(0.1, 0.9, 0.05)
    rng = np.random.default_rng(args.seed)
    print("epsilon " + " ".join(f"{e:5.2f}" for e in epsilons) + "  P(text's outcome)")
    for name, (zero, values, n, m) in READINGS.items():
        fractions = {e: feasible_fraction(rng, e, args.draws, zero, values, n, m) for e in epsilons}
        print(name)
        print("        " + " ".join(f"{fractions[e]:5.3f}" for e in epsilons)
              + f"  {text_outcome_probability(fractions):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
