"""skyground/RelayMove-v0: a relay of Sec. 3.2 choosing its move, as a gymnasium environment.

The runs are ``relays-independent`` with the schedule shortened (a 1 s takeoff, a 0.2 s
deployment from 1.3 s, the sensors starting with the first call at 1.5 s) so an episode of a few
moves costs seconds; the environment, the relay and the channel are the real ones.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from bridge.scenario import ScenarioError  # noqa: E402
from bridge.schemas.clock import SchemaError  # noqa: E402
from bridge.schemas.net import RssReport  # noqa: E402
from bridge.schemas.relay_agent import RelayDecision, decode_move, encode_move  # noqa: E402
from mission.relays.agent_relay import NO_SENSOR_STATE, observe  # noqa: E402
from mission.relays.qlearning import ACTIONS  # noqa: E402
from skyground.gym_relay import ENV_ID, RelayMoveEnv  # noqa: E402

LEARNERS = ("r1_learn", "r2_learn", "r3_learn")
SENSORS = ("sensor0", "sensor1", "sensor2", "sensor3")
FIRST_CALL_S = 1.5
FAST = {**{f"{r}.{k}": v for r in LEARNERS for k, v in (("takeoff_s", 1.0), ("deploy_at_s", 1.3), ("deploy_s", 0.2))},
        **{f"{s}.start_at_s": FIRST_CALL_S for s in SENSORS}}
STAY = ACTIONS.index("stay")


def _episode(env: RelayMoveEnv, seed: int, policy) -> tuple[float, list[int], list[int], dict]:
    """One episode: its return, the actions, the observations (the reset's first), the relay's summary."""
    observation, info = env.reset(seed=seed)
    assert info["t_s"] == FIRST_CALL_S and info["seed"] == seed
    observations, actions, total = [int(observation)], [], 0.0
    truncated = False
    while not truncated:
        action = policy()
        observation, reward, terminated, truncated, info = env.step(action)
        assert not terminated and reward in (0.0, 100.0)
        assert (reward == 100.0) == (info["rss_dbw"] > -70.0)  # (3.29), v = -70 dBW
        assert (int(observation) == NO_SENSOR_STATE) == (info["sensors_in_vicinity"] == 0)
        observations.append(int(observation))
        actions.append(int(action))
        total += reward
    return total, actions, observations, env.last_summary["participants"]["r1_learn"]


@pytest.mark.slow
def test_gymnasium_env_checker_passes(tmp_path):
    env = gymnasium.make(ENV_ID, overrides=FAST, max_decisions=2, out_dir=tmp_path)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()
    runs = sorted(tmp_path.glob("episode-*"))
    assert runs and all(json.loads((run / "summary.json").read_text())["completed"] for run in runs)


@pytest.mark.slow
def test_random_and_do_nothing_policies_run_an_episode(tmp_path, capsys):
    env = RelayMoveEnv(overrides={**FAST, "duration_s": 3.8}, out_dir=tmp_path)
    rng = np.random.default_rng(7)
    try:
        assert env.calls_in_run == 10  # calls at 1.5, 1.75, ..., 3.75 s: 9 moves
        random_return, random_actions, _, random_relay = _episode(env, 1, lambda: int(rng.integers(5)))
        still_return, still_actions, still_seen, still_relay = _episode(env, 1, lambda: STAY)
    finally:
        env.close()
    for actions, relay in ((random_actions, random_relay), (still_actions, still_relay)):
        assert len(actions) == 9 and relay["decisions"] == 10 and relay["refused_moves"] == 0
        assert relay["moves"] == {a: actions.count(i) for i, a in enumerate(ACTIONS)}  # every move arrived once
    assert len(set(random_actions)) > 1
    assert len(still_seen) == 10 and 0 <= random_return <= 900 and 0 <= still_return <= 900
    with capsys.disabled():
        print(f"\nRelayMove-v0, 9 moves from 1.5 s, seed 1: random policy return {random_return:g}, "
              f"do-nothing (Stay) {still_return:g}")


def test_episodes_go_to_a_temporary_folder_that_close_removes():
    env = RelayMoveEnv(overrides=FAST)
    folder = env.out_dir
    assert folder.is_dir() and env.scenario_path.parent == folder
    env.close()
    assert not folder.exists()


def test_learner_must_be_a_learning_relay():
    with pytest.raises(ScenarioError, match=r"learner='sensor0' is not a learning relay .*r1_learn, r2_learn"):
        RelayMoveEnv(learner="sensor0")
    with pytest.raises(ScenarioError, match="holds no move"):
        RelayMoveEnv(overrides={"duration_s": 8.2})  # the first call at 8 s, the next due at 8.25


def _report(rss_per_antenna: dict[str, list[float]]) -> RssReport:
    """net/rss/relays-0 with these neighbours' RSS at the four antennas, dBW."""
    n = len(rss_per_antenna)
    table = np.array(list(rss_per_antenna.values()), dtype=np.float32)
    best = table.argmax(axis=1).astype(np.uint8)
    return RssReport(0, "relays-0", tuple(rss_per_antenna), table, table.max(axis=1), best, np.ones(n, bool),
                     table.max(axis=0), float(table.max()), int(table.max(axis=0).argmax()))


def test_observation_is_the_best_antenna_over_the_sensors_in_the_vicinity():
    report = _report({"base": [-40.0, -40.0, -40.0, -40.0],          # not a sensor: never counted (3.27)
                      "sensors-0": [-73.0, -80.0, -76.0, -90.0],
                      "sensors-1": [-73.0, -90.0, -71.0, -90.0],
                      "sensors-2": [-20.0, -20.0, -20.0, -20.0]})   # out of the vicinity
    sensors = ("sensors-0", "sensors-1", "sensors-2")
    state, rss, rho = observe(report, sensors, [True, True, False], -70.0)
    # (3.27): antenna 1 sums two -73 dBW signals, -69.99 dBW; antenna 3 -76 and -71: -69.81 dBW
    assert state == 2 and rss == pytest.approx(10 * np.log10(10 ** -7.6 + 10 ** -7.1)) and rho == 100.0
    state, rss, rho = observe(report, sensors, [True, False, False], -70.0)
    assert (state, rss, rho) == (0, pytest.approx(-73.0), 0.0)  # (3.29): not above v
    state, rss, rho = observe(report, sensors, [False, False, False], -70.0)
    assert (state, rss, rho) == (NO_SENSOR_STATE, -np.inf, 0.0)  # (3.28) names no antenna


def test_decision_and_move_payloads_round_trip_and_refuse_the_wrong_schema():
    for decision in (RelayDecision(8_000_000, 0, 3, -61.25, 100.0, 2), RelayDecision(8_250_000, 1, 4, -np.inf, 0.0, 0)):
        assert RelayDecision.decode(decision.encode()) == decision
    assert [decode_move(encode_move(u)) for u in range(5)] == list(range(5))
    for bad in (b"5", b"-1", b"12", b"north", b""):
        with pytest.raises(SchemaError):
            decode_move(bad)
    with pytest.raises(SchemaError, match="expected a relay decision"):
        RelayDecision.decode(b'{"schema": "coalition"}')
