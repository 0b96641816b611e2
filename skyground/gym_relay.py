"""A gymnasium environment over the Python API: a relay of Sec. 3.2 choosing its move.

``skyground/RelayMove-v0`` (registered when this module is imported; ``gymnasium.make(
"skyground.gym_relay:skyground/RelayMove-v0")`` imports it) is one aerial relay of the
``relays-*`` missions (Sec. 3.2.5: four ground sensors, three relays, a base station,
Table 3.1's channel) whose choice at each call of Algorithm 3.2 is the agent's. The other
two relays keep learning by Algorithm 3.2 as in the scenario; the sensors drive to their
targets as in the scenario. Install with ``pip install 'skyground[gym]'``.

- **Action** ``Discrete(5)``: North, South, East, West, Stay (e_1 = +x, e_2 = -x,
  e_3 = +y, e_4 = -y, e_5 = 0 of Sec. 3.2.4); the relay's (3.26) then pulls it to
  q_ref = q_rj + Delta_l e_u, Delta_l = 0.75 m.
- **Observation** ``Discrete(5)``: the state x_j of Sec. 3.2.4, the antenna A_rj of (3.28)
  whose aggregate RSS (3.27) over the sensors in the relay's vicinity is highest (0-3 for
  antennas 1-4), or 4 when no sensor is in the vicinity, where (3.28) names no antenna
  (:mod:`mission.relays.agent_relay`; docs/sdk.md, "A gymnasium environment").
- **Reward** rho_j of (3.29): 100 if RSS_rj > v = -70 dBW, else 0, observed at the call
  after the move (rho^{t+1} of (3.30)).
- **Step**: one call of Algorithm 3.2, ``learn_period_s`` = 0.25 s = 25 lockstep steps of
  the API. **Episode**: from the first call (8 s into the run, after the takeoff and the
  deployment) to the last call the run's duration holds (119 moves in the 38 s of
  ``relays-independent``); it ends truncated (the mission has no terminal state).
- ``reset(seed=...)`` reopens the scenario with that scenario seed (a seedless reset draws
  one from the environment's generator) and steps it to the first call.

Each episode is a real run of :func:`skyground.open` with its run folder
(:attr:`RelayMoveEnv.run_dir`); ``info`` holds the call's sim time and number, RSS_rj and
the sensors in the vicinity (and the scenario seed after a reset).
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from bridge.provenance import scenario_toml
from bridge.scenario import ParticipantSpec, Scenario, ScenarioError, apply_overrides, check_parameters, load
from bridge.schemas.relay_agent import RelayDecision, decision_key, encode_move, move_key
from mission.relays.agent_relay import N_STATES
from mission.relays.qlearning import N_ACTIONS
from skyground.api import Simulation, override_assignments
from skyground.api import open as open_simulation

ENV_ID = "skyground/RelayMove-v0"
LEARNING_MODULE = "mission.relays.learning_relay"
AGENT_MODULE = "mission.relays.agent_relay"
LEARNING_ONLY = ("w", "eta", "gamma", "learn_with", "reduce", "settle_s")
"""A learning relay's parameters of Algorithm 3.2 itself: the agent's business, not the relay's."""


def agent_scenario(scenario: str | Path, learner: str,
                   overrides: Mapping[str, Any] | Sequence[str] | None = None) -> Scenario:
    """``scenario`` with learning relay ``learner`` moved by an agent, checked.

    ``overrides`` (as :func:`skyground.open` takes them) apply first, to the scenario as
    written. ``learner`` becomes a :mod:`mission.relays.agent_relay` participant of the
    same name with the same flight, spring and schedule parameters; the other learning
    relays stop expecting its Q tables (``learn_with`` without its relay): it sends none.

    Raises
    ------
    bridge.scenario.ScenarioError
        The scenario or an override is wrong, or ``learner`` is not a learning relay of it.
    """
    base = load(str(scenario))
    assignments = override_assignments(overrides)
    base = apply_overrides(base, assignments) if assignments else base
    learners = [spec.name for spec in base.participants if spec.module == LEARNING_MODULE]
    if learner not in learners:
        raise ScenarioError(f"{base.source}: learner={learner!r} is not a learning relay of {base.name} "
                            f"(learning relays: {', '.join(learners) or 'none'})")
    relay = next(spec for spec in base.participants if spec.name == learner).params["relay"]
    specs = []
    for spec in base.participants:
        if spec.name == learner:
            params = {k: v for k, v in spec.params.items() if k not in LEARNING_ONLY}
            spec = ParticipantSpec(spec.name, AGENT_MODULE, params)
        elif spec.module == LEARNING_MODULE and relay in spec.params.get("learn_with", ()):
            spec = replace(spec, params={**spec.params,
                                         "learn_with": [r for r in spec.params["learn_with"] if r != relay]})
        specs.append(spec)
    return apply_overrides(replace(base, participants=tuple(specs)), [])  # every check again


class RelayMoveEnv(gymnasium.Env):
    """One relay of Sec. 3.2 choosing its move (module docstring).

    Parameters
    ----------
    scenario : str or Path
        A bundled scenario name or scenario file with learning relays
        (``relays-independent``: the others learn alone, w = 1; ``relays-cooperative``:
        they share tables with each other, w = 0.5).
    learner : str
        The learning relay participant the agent replaces (``r1_learn``: relays-0, the
        one with the base station among its springs).
    overrides : mapping or sequence of str, optional
        Scenario fields to change, as :func:`skyground.open` takes them, by the
        scenario's own names (``{"r1_learn.deploy_s": 2.0, "duration_s": 12.0}``).
    max_decisions : int, optional
        End an episode (truncated) after this many moves, before the run's duration.
    out_dir : str or Path, optional
        Folder for the episodes' run folders (``episode-0000``, ...), kept. Default: a
        temporary folder holding only the current episode, removed by :meth:`close`.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path = "relays-independent", learner: str = "r1_learn",
                 overrides: Mapping[str, Any] | Sequence[str] | None = None, max_decisions: int | None = None,
                 out_dir: str | Path | None = None) -> None:
        if max_decisions is not None and max_decisions < 1:
            raise ValueError(f"max_decisions must be >= 1, got {max_decisions}")
        self.learner, self.max_decisions = learner, max_decisions
        self.scenario = agent_scenario(scenario, learner, overrides)
        relay = check_parameters(self.scenario)[learner]
        step_us = self.scenario.step_us
        first_call_us = round((relay.deploy_at_s + relay.deploy_s) * 1e6)
        self.period_steps = round(relay.learn_period_s * 1e6) // step_us
        if self.scenario.steps is None:
            raise ScenarioError(f"{self.scenario.source}: the run has no end (duration_s = inf); "
                                "an episode needs a duration")
        last_step_us = (self.scenario.steps - 1) * step_us
        if first_call_us > last_step_us - self.period_steps * step_us:
            raise ScenarioError(f"{self.scenario.source}: the run's duration ({self.scenario.duration_s:g} s) "
                                f"holds no move after the first call at {first_call_us / 1e6:g} s")
        self.calls_in_run = (last_step_us - first_call_us) // (self.period_steps * step_us) + 1
        self.keep_runs = out_dir is not None
        self.out_dir = Path(out_dir) if self.keep_runs else Path(tempfile.mkdtemp(prefix="skyground-relaymove-"))
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.scenario_path = self.out_dir / f"{Path(str(scenario)).stem}-{learner}-agent.toml"
        self.scenario_path.write_text(scenario_toml(self.scenario))
        self.observation_space = spaces.Discrete(N_STATES)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.decision_key = decision_key(learner)
        self.move_key = move_key(learner)
        self.sim: Simulation | None = None
        self.episodes = 0
        self.last_summary: dict | None = None
        self._decision: RelayDecision | None = None
        self._moves = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.int64, dict]:
        """Reopen the scenario (scenario seed ``seed``, or one drawn) and step to the first call."""
        super().reset(seed=seed)
        self._close_run()
        if not self.keep_runs and self.episodes:
            shutil.rmtree(self._run_dir(self.episodes - 1), ignore_errors=True)
        run_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        self.sim = open_simulation(self.scenario_path, seed=run_seed, out=self._run_dir(self.episodes),
                                   publishes=[self.move_key])
        self.episodes += 1
        self._moves = 0
        self._decision = None
        self._decision = self._next_decision(limit_steps=self.scenario.steps)
        return np.int64(self._decision.state), self._info(run_seed)

    def step(self, action: Any) -> tuple[np.int64, float, bool, bool, dict]:
        """Send move ``action``; step to the next call: its state, its reward (3.29), not
        terminated, truncated at the episode's last call."""
        if self.sim is None or self.sim.ended:
            raise RuntimeError("step: call reset() first (the episode is over)")
        if not self.action_space.contains(action):
            raise ValueError(f"step: action must be one of 0-{N_ACTIONS - 1}, got {action!r}")
        self.sim.publish(self.move_key, encode_move(int(action)))
        self._moves += 1
        self._decision = self._next_decision(limit_steps=self.period_steps)
        truncated = self._decision.call + 1 >= self.calls_in_run or self._moves == self.max_decisions
        info = self._info(None)
        if truncated:
            self.last_summary = self.sim.close()
        return np.int64(self._decision.state), float(self._decision.reward), False, truncated, info

    def close(self) -> None:
        """Close the open run; remove the temporary folder (``out_dir`` given: keep every run)."""
        self._close_run()
        if not self.keep_runs:
            shutil.rmtree(self.out_dir, ignore_errors=True)
        super().close()

    def _next_decision(self, limit_steps: int) -> RelayDecision:
        """Step until the relay's next call has published its decision (at most ``limit_steps``)."""
        seen = -1 if self._decision is None else self._decision.call
        for _ in range(limit_steps):
            self.sim.step()
            decision = self.sim.latest(self.decision_key, None)  # decoded by skyground.api_values
            if decision is not None and decision.call > seen:
                return decision
        raise RuntimeError(f"{self.learner}: no decision after {limit_steps} steps (at {self.sim.t_s:g} s): "
                           "is the relay flying? (summary.json of the run says more)")

    def _info(self, run_seed: int | None) -> dict:
        d = self._decision
        info = {"t_s": d.t_us / 1e6, "call": d.call, "rss_dbw": d.rss_dbw,
                "sensors_in_vicinity": d.sensors_in_vicinity}
        if run_seed is not None:
            info["seed"] = run_seed
        return info

    @property
    def run_dir(self) -> Path | None:
        """The current (or last) episode's run folder; None before the first reset."""
        return self._run_dir(self.episodes - 1) if self.episodes else None

    def _run_dir(self, episode: int) -> Path:
        return self.out_dir / f"episode-{episode:04d}"

    def _close_run(self) -> None:
        if self.sim is not None:
            self.last_summary = self.sim.close()
            self.sim = None


gymnasium.register(id=ENV_ID, entry_point=RelayMoveEnv)
