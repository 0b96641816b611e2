"""A relay of Sec. 3.2 whose move is chosen outside the run: by an agent through the Python API.

The relay flies like :mod:`mission.relays.learning_relay` (takeoff, the initial deployment
of Sec. 3.2.5, then the virtual springs (3.26) with q_ref every bus step), but the choice of
Algorithm 3.2, line 2, is not its own. At each call of the algorithm (every
``learn_period_s`` from ``deploy_at_s + deploy_s``, the grid every learning relay uses) it
publishes what the relay observes on ``mission/<name>/decision``: the state of (3.28) and
the reward of (3.29) (:class:`bridge.schemas.relay_agent.RelayDecision`). The move comes
back on ``mission/<name>/move`` (:func:`bridge.schemas.relay_agent.encode_move`: 0-4,
North, South, East, West, Stay of :data:`mission.relays.qlearning.ACTIONS`); from the step
it arrives q_ref is q_rj + Delta_l e_u (Sec. 3.2.4), with q_rj the relay's position then,
clamped into the workspace as the learning relay's is. Through the API the
move published right after a decision's step arrives two bus steps after it (the lockstep
delivery of docs/bus.md), 20 ms of the 0.25 s period at the 10 ms step.

The state (:func:`observe`) has a fifth value beside the four antennas of (3.28): no sensor
in the vicinity (none heard there). Then the sum of (3.27) is empty, every antenna's RSS is -inf and (3.28)
names no antenna (:mod:`~mission.relays.learning_relay` holds its reference then,
docs/relays.md "Decisions"; here the agent sees the fifth state and chooses). The reward
is (3.29) as printed: 0 then.

:mod:`skyground.gym_relay` puts this participant in place of one learning relay and makes a
gymnasium environment of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bridge.inbox import Inbox
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import SchemaError
from bridge.schemas.net import RssReport
from bridge.schemas.relay_agent import RelayDecision, decision_key, decode_move, move_key
from mission.kit.bodies import BodyTracker, RssTracker
from mission.kit.flight import FlightConfig, OffboardFlight
from mission.relays.antenna_state import N_ANTENNAS, antenna_state, reward, sensor_aggregate, sensor_rss
from mission.relays.obstacles import load_world
from mission.relays.qlearning import ACTIONS, N_ACTIONS, reference_position
from mission.relays.springs import SpringGains, spring_acceleration
from vehicles.params import load_quadrotor_params

NO_SENSOR_STATE = N_ANTENNAS
"""The state when no sensor is in the relay's vicinity (0-3 are the antennas 1-4 of (3.28))."""
N_STATES = N_ANTENNAS + 1


@dataclass(frozen=True)
class Params:
    """Scenario parameters of a relay moved by an agent (Table 3.1 defaults, as a learning relay's)."""

    relay: str = param(ref="body", doc="the quadrotor relay (its mocap/<relay> stream and radio)")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    springs: tuple[str, ...] = param(doc="D_rj of (3.26): the relays (bodies) and the base it keeps mu_r from")
    sensors: tuple[str, ...] = param(ref="body", doc="the ground sensors (S)")
    deploy_reference: tuple[float, float] | None = param(None, unit="m",
                                                         doc="fixed q_ref of the deployment (none: k4 = 0)")
    base: str = param("base", doc="name of the base station in springs (its position is the world's)")
    world: str = param("fig_3_3", doc="world of the run (mission/relays/worlds/<name>.toml or a path): the base")
    delta_l: float = param(0.75, unit="m", gt=0, symbol="Delta L", doc="reference step of a move, Table 3.1")
    k2: float = param(5.75, unit="1/s^2", ge=0, symbol="k_2 (3.26)", doc="spring constant, Table 3.1")
    k3: float = param(3.75, unit="1/s", ge=0, symbol="k_3 (3.26)", doc="damping, Table 3.1")
    k4: float = param(2.5, unit="1/s^2", ge=0, symbol="k_4 (3.26)", doc="pull to q_ref, Table 3.1")
    mu_r: float = param(1.5, unit="m", gt=0, symbol="mu_r (3.26)", doc="spring rest length, Table 3.1")
    vicinity_m: float = param(1.0, unit="m", gt=0, symbol="delta (3.15)",
                              doc="sensors within this (x-y) are in N_rj for (3.27), Sec. 3.2.5")
    threshold_db: float = param(-70.0, unit="dBW", symbol="v (3.29)", doc="reward threshold, Table 3.1")
    height_m: float = param(1.0, unit="m", gt=0, doc="flight height above the obstacles (chosen)")
    takeoff_s: float = param(3.0, unit="s", gt=0, doc="minimum-jerk climb to the height")
    deploy_at_s: float = param(4.0, unit="s", ge=0, doc="bus time the deployment starts (every relay is up)")
    deploy_s: float = param(4.0, unit="s", gt=0, doc="length of the deployment, Sec. 3.2.5 (~4 s)")
    learn_period_s: float = param(0.25, unit="s", gt=0, doc="a decision is asked for this often, Sec. 3.2.5")
    max_total_thrust_n: float | None = param(None, unit="N", gt=0, symbol="4 f_max",
                                             doc="thrust of normalized command 1 (default: the vehicle's)")

    def __post_init__(self) -> None:
        if self.relay in self.springs:
            raise ParamError("springs", f"{self.relay!r} cannot be its own neighbour")


def observe(report: RssReport | None, sensors: Sequence[str], in_vicinity: Sequence[bool],
            threshold_db: float) -> tuple[int, float, float]:
    """(state, RSS_rj in dBW, reward) of the relay: (3.27), (3.28) with the no-sensor state, (3.29).

    Parameters
    ----------
    report : the relay radio's newest RSS table (``net/rss/<relay>``), or None before one.
    sensors : the sensors' names; in_vicinity : whether each is in N_rj (3.15).
    threshold_db : v of (3.29).
    """
    rss_rj, antenna = antenna_state(sensor_aggregate(sensor_rss(report, sensors), in_vicinity))
    state = antenna if math.isfinite(rss_rj) else NO_SENSOR_STATE
    return state, rss_rj, reward(rss_rj, threshold_db)


class AgentRelay:
    """The relay's mission process (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        step = context.step_us
        self.gains = SpringGains(p.k2, p.k3, p.k4, p.mu_r)
        thrust = p.max_total_thrust_n or load_quadrotor_params().max_total_thrust_n
        self.flight = OffboardFlight(p.system_id, FlightConfig(p.height_m, thrust, takeoff_s=p.takeoff_s,
                                                             step_s=step * 1e-6))
        world = load_world(p.world)
        self.workspace = world.workspace
        self.base_position = np.array([*world.base, 0.0])  # fixed: no mocap stream
        self.bodies = BodyTracker(dict.fromkeys((p.relay, *(n for n in p.springs if n != p.base), *p.sensors)),
                                  velocities=(p.relay,))  # only its own velocity enters (3.26)
        self.rss = RssTracker(p.relay)
        self.decision_key, self.move_key = decision_key(context.name), move_key(context.name)
        self.publishes = (self.flight.in_key, self.decision_key)
        self.subscribes = {**self.bodies.subscribes, **self.rss.subscribes, self.flight.out_key: None,
                           self.move_key: None}  # raw: a malformed move is counted, not fatal
        self.deploy_us = round(p.deploy_at_s * 1e6)
        self.learn_us = self.deploy_us + round(p.deploy_s * 1e6)
        self.period_us = round(p.learn_period_s * 1e6)
        if self.period_us % step or self.learn_us % step:
            raise ParamError("learn_period_s", f"must be a multiple of the bus step ({step} us)")
        self.q_ref: np.ndarray | None = None if p.deploy_reference is None else np.array(p.deploy_reference)
        self.calls = 0
        self.rewards: list[float] = []
        self.states = np.zeros(N_STATES, int)
        self.moves = np.zeros(N_ACTIONS, int)
        self.refused_moves = 0

    def _take_moves(self, inbox: Inbox, position: np.ndarray) -> None:
        """q_ref from the newest valid move that arrived (a malformed one is counted, not applied)."""
        for item in inbox.get(self.move_key):
            try:
                u = decode_move(item.payload)
            except SchemaError:
                self.refused_moves += 1
                continue
            self.q_ref = reference_position(position, u, self.p.delta_l, self.workspace)
            self.moves[u] += 1

    def _decide(self, info: StepInfo, position: np.ndarray) -> None:
        """One call of Algorithm 3.2: publish the state and reward; the move comes back later."""
        p = self.p
        near = [math.dist(self.bodies.position(s)[:2], position[:2]) <= p.vicinity_m for s in p.sensors]
        state, rss_rj, rho = observe(self.rss.report, p.sensors, near, p.threshold_db)
        call = (info.t_us - self.learn_us) // self.period_us
        decision = RelayDecision(info.t_us, call, state, rss_rj, rho, sum(near))
        self.context.publish(self.decision_key, decision.encode())
        self.calls += 1
        self.rewards.append(rho)
        self.states[state] += 1

    def _acceleration(self, info: StepInfo, inbox: Inbox) -> np.ndarray | None:
        p, t = self.p, info.t_us
        if not self.flight.flying or not self.bodies.ready() or t < self.deploy_us:
            return None
        me = self.bodies.get(p.relay)
        neighbours = [self.base_position if n == p.base else self.bodies.position(n) for n in p.springs]
        if t < self.learn_us:  # initial deployment, Sec. 3.2.5
            return spring_acceleration(me.position, me.velocity, neighbours, self.q_ref, self.gains,
                                       k4=None if self.q_ref is not None else 0.0)
        self._take_moves(inbox, me.position)
        if (t - self.learn_us) % self.period_us == 0:
            self._decide(info, me.position)
        return spring_acceleration(me.position, me.velocity, neighbours, self.q_ref, self.gains)

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self.bodies.update(inbox)
        self.rss.update(inbox)
        u = self._acceleration(info, inbox)
        frames = self.flight.step(info.t_us, inbox.payload(self.flight.out_key), self.bodies.get(self.p.relay), u)
        if frames:
            self.context.publish(self.flight.in_key, frames)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        return {
            "relay": self.p.relay,
            "phase": self.flight.phase.name.lower(),
            "decisions": self.calls,
            "reward_fraction": round(float(np.mean(self.rewards)) / 100.0, 4) if self.rewards else None,
            "states": {**{f"antenna_{k + 1}": int(n) for k, n in enumerate(self.states[:N_ANTENNAS])},
                       "no_sensor": int(self.states[NO_SENSOR_STATE])},
            "moves": {a: int(n) for a, n in zip(ACTIONS, self.moves)},
            "refused_moves": self.refused_moves,
            "refused_commands": self.flight.refused,
        }


def create(context: ParticipantContext) -> AgentRelay:
    return AgentRelay(context)
