"""Cooperative Q-learning of the relays, (3.30)-(3.32) and Algorithm 3.2.

Four states (the best antenna, (3.28)) and five actions (North, South, East, West, Stay
with the unit vectors e_1 = +x, e_2 = -x, e_3 = +y, e_4 = -y, e_5 = 0 as Sec. 3.2.4
names them), so each relay holds 4 x 5 tables.

Readings of (3.31) (see docs/relays.md, "Decisions"):

- the neighbours' tables are combined entry by entry, at the same (x, u) as the relay's
  own (all relays share one state and action space); their value at the neighbour's own
  current pair (x_i, u_i) would put a different pair's value into Q_j(x_j, u_j);
- the neighbours' term is their *mean*, so w is the weight of the relay's own knowledge
  and 1 - w that of its neighbours'; the sum would weigh them (1 - w) |B_rj| and, with two
  neighbours and w = 0.5, grow the table past the bound rho_max / (1 - gamma);
- the relay's own term is its newest Q-bar (t + 1, the update (3.30) just made: with
  Q-bar^t the update would be discarded), the neighbours' are the newest that reached it
  over the radio (their last update, t); a neighbour whose table was lost is left out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mission.relays.antenna_state import N_ANTENNAS

ACTIONS = ("north", "south", "east", "west", "stay")
ACTION_VECTORS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.0, 0.0]])
N_ACTIONS = len(ACTIONS)


def empty_table() -> NDArray[np.float64]:
    """Q^0 = 0, shape (4 states, 5 actions) (Algorithm 3.2, "e.g. Q_j^0 <- 0")."""
    return np.zeros((N_ANTENNAS, N_ACTIONS))


def individual_update(q: NDArray[np.float64], x: int, u: int, rho: float, x_next: int | None,
                      eta: float, gamma: float) -> NDArray[np.float64]:
    """Q-bar^{t+1} of (3.30): a copy of ``q`` with the entry (x, u) updated.

    Q-bar(x, u) = Q(x, u) + eta [rho + gamma max_u' Q(x', u') - Q(x, u)].
    ``x_next = None`` (the move left no sensor in the vicinity: no state of (3.28)) ends
    the episode there: nothing is bootstrapped, Q-bar(x, u) = Q(x, u) + eta [rho - Q(x, u)].
    """
    q_bar = q.copy()
    future = 0.0 if x_next is None else gamma * q[x_next].max()
    q_bar[x, u] = q[x, u] + eta * (rho + future - q[x, u])
    return q_bar


def cooperative_combine(own: NDArray[np.float64], neighbours: Sequence[NDArray[np.float64]],
                        w: float, reduce: str = "mean") -> NDArray[np.float64]:
    """Q^{t+1} of (3.31): w Q-bar_j + (1 - w) (mean or sum of the neighbours' Q-bar).

    ``neighbours`` holds the tables that arrived (none: the relay's own, whatever w);
    ``reduce="sum"`` is (3.31) as printed, kept to measure it.
    """
    if not neighbours or w == 1.0:
        return own.copy()
    stacked = np.stack(neighbours)
    others = stacked.mean(axis=0) if reduce == "mean" else stacked.sum(axis=0)
    return w * own + (1.0 - w) * others


def exploration_probability(t: int) -> float:
    """epsilon_t = 1 / (t + 1) of Algorithm 3.2, line 2 (t = 0, 1, 2, ... learning steps)."""
    return 1.0 / (t + 1.0)


def choose_action(q: NDArray[np.float64], x: int, t: int, rng: np.random.Generator) -> int:
    """epsilon-greedy (3.32): argmax_u Q(x, u) with probability 1 - 1/(t+1), else uniform.

    Ties of the argmax are broken uniformly at random: with Q^0 = 0 a lowest-index rule
    would send every unrewarded relay North (+x) at every exploiting step. Draw order (one
    uniform, then one integer) is fixed so a seed gives one run.
    """
    explore = rng.random() < exploration_probability(t)
    best = np.flatnonzero(q[x] == q[x].max())
    if explore:
        return int(rng.integers(N_ACTIONS))
    return int(best[rng.integers(best.size)]) if best.size > 1 else int(best[0])


def reference_position(q_r: NDArray[np.float64], u: int, delta_l: float,
                       workspace: tuple[float, ...] | None = None) -> NDArray[np.float64]:
    """q_ref = q_rj + Delta_l e_u, m, x-y, shape (2,) (Sec. 3.2.4, e.g. East: + Delta_l e_3).

    With ``workspace`` (x_min, x_max, y_min, y_max, ...) q_ref is clamped into it: the relays
    serve sensors that stay in W (Sec. 3.2.5), and a reference outside W would pull a relay
    out of the lab (docs/relays.md, "Decisions").
    """
    q_ref = np.asarray(q_r, dtype=float)[:2] + delta_l * ACTION_VECTORS[u]
    if workspace is not None:
        x0, x1, y0, y1 = workspace[:4]
        q_ref = np.clip(q_ref, (x0, y0), (x1, y1))
    return q_ref


class RelayLearner:
    """Algorithm 3.2 for one relay, called every learning period (0.25 s).

    Call :meth:`learn` with the state and reward observed now; it applies (3.30) to the
    previous state-action pair, (3.31) with the neighbours' tables received since, and
    returns the next action (3.32). :attr:`q_bar` is what the relay sends its neighbours.
    """

    def __init__(self, eta: float, gamma: float, w: float, rng: np.random.Generator,
                 reduce: str = "mean") -> None:
        self.eta, self.gamma, self.w, self.reduce = eta, gamma, w, reduce
        self.rng = rng
        self.q = empty_table()
        self.q_bar = empty_table()
        self.t = 0
        self.previous: tuple[int, int] | None = None  # (x^t, u^t) waiting for its reward
        self.combined_with: list[int] = []  # neighbours combined per step (for the summary)

    def learn(self, x: int | None, rho: float, neighbour_tables: Sequence[NDArray[np.float64]]) -> int | None:
        """One call of Algorithm 3.2: update with (x, rho) and return the action u^t.

        ``x = None`` is the no-sensor case (no sensor in the vicinity, so (3.27)-(3.28) give
        no state): the previous pair's update ends there (:func:`individual_update` with no
        next state), the neighbours' tables are still combined, no action is chosen (None:
        the relay holds its reference, docs/relays.md "Decisions") and the next call starts
        a new episode with no pair waiting for its reward; while it holds, Q-bar is its Q
        as it stands, so (3.31) is a consensus step with the tables that arrived. The call
        still counts in t.
        """
        if self.previous is not None:
            x_prev, u_prev = self.previous
            self.q_bar = individual_update(self.q, x_prev, u_prev, rho, x, self.eta, self.gamma)
        elif x is None:  # holding with no pair to update: its own knowledge as it stands
            self.q_bar = self.q.copy()
        if self.previous is not None or (x is None and neighbour_tables):
            self.q = cooperative_combine(self.q_bar, neighbour_tables, self.w, self.reduce)
            self.combined_with.append(len(neighbour_tables))
        self.t += 1
        if x is None:
            self.previous = None
            return None
        u = choose_action(self.q, x, self.t - 1, self.rng)
        self.previous = (x, u)
        return u
