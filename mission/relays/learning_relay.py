"""One aerial relay of Sec. 3.2 as its own mission process: springs (3.26) + Algorithm 3.2.

Observes its own and its spring neighbours' poses on ``mocap/<name>``, the sensors' poses
(which sensors are in its vicinity, (3.15)), and its radio's RSS table ``net/rss/<relay>``
(the per-antenna RSS of every sensor, from which (3.27)-(3.28) give the state and (3.29)
the reward). Flies through MAVLink (:class:`mission.kit.flight.OffboardFlight`:
takeoff to its height, then the horizontal acceleration of (3.26) by dynamic inversion).

Schedule (bus time): takeoff; from ``deploy_at_s`` the initial deployment (Sec. 3.2.5:
(3.26) with q_ref fixed at ``deploy_reference``, or k4 = 0 without one) for ``deploy_s``;
then Algorithm 3.2 every ``learn_period_s`` on a grid shared by every relay, each call
choosing q_ref = q_rj + Delta_l e_u, clamped into the world's workspace, and sending Q-bar_j
to each relay in ``learn_with`` as a payload through the channel (``net/tx/<relay>``);
tables arrive on ``net/rx/<relay>``. A call with no sensor in the vicinity has no state of
(3.28): the relay holds its q_ref (docs/relays.md, "Decisions"). ``learn = false`` is the
hold baseline: the deployment's (3.26) runs to the end and Algorithm 3.2 is never called.
Each call's row of ``<name>.csv`` and the chosen q_ref go out on ``mission/<name>/state``
too (:class:`bridge.schemas.mission_state.MissionState`), for the recording and the live view.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.inbox import Inbox
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.records import record_dict
from bridge.schemas.keys import mission_state_key, rx_key, tx_key
from bridge.schemas.mission_state import MissionState
from bridge.schemas.net import Medium, PayloadRx, PayloadTx
from bridge.timeseries import TimeSeriesWriter
from mission.relays.records import HOLD, NO_SENSOR, LearningRecord
from mission.relays.antenna_state import antenna_state, reward, sensor_aggregate, sensor_rss
from mission.relays.exchange import ExchangeLedger, encode_table
from mission.relays.obstacles import load_world
from mission.kit.bodies import BodyTracker, RssTracker
from mission.relays.qlearning import ACTIONS, RelayLearner, reference_position
from mission.relays.springs import SpringGains, spring_acceleration
from mission.kit.flight import FlightConfig, OffboardFlight
from vehicles.params import load_quadrotor_params


@dataclass(frozen=True)
class Params:
    """Scenario parameters of one learning relay (Table 3.1 defaults)."""

    relay: str = param(ref="body", doc="the quadrotor relay (its mocap/<relay> stream and radio)")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    springs: tuple[str, ...] = param(doc="D_rj of (3.26): the relays (bodies) and the base it keeps mu_r from")
    sensors: tuple[str, ...] = param(ref="body", doc="the ground sensors (S)")
    learn_with: tuple[str, ...] = param((), ref="body", doc="B_rj of (3.31): relays it exchanges Q-bar with")
    deploy_reference: tuple[float, float] | None = param(None, unit="m",
                                                         doc="fixed q_ref of the deployment (none: k4 = 0)")
    base: str = param("base", doc="name of the base station in springs (its position is the world's)")
    world: str = param("fig_3_3", doc="world of the run (mission/relays/worlds/<name>.toml or a path): the base")
    w: float = param(0.5, ge=0, le=1, symbol="w (3.31)", doc="trust weight: 1 independent, 0.5 cooperative")
    eta: float = param(0.2, gt=0, le=1, symbol="eta (3.30)", doc="learning rate, Table 3.1")
    gamma: float = param(0.25, gt=0, le=1, symbol="gamma (3.30)", doc="discount factor, Table 3.1")
    delta_l: float = param(0.75, unit="m", gt=0, symbol="Delta L", doc="reference step of an action, Table 3.1")
    k2: float = param(5.75, unit="1/s^2", ge=0, symbol="k_2 (3.26)", doc="spring constant, Table 3.1")
    k3: float = param(3.75, unit="1/s", ge=0, symbol="k_3 (3.26)", doc="damping, Table 3.1")
    k4: float = param(2.5, unit="1/s^2", ge=0, symbol="k_4 (3.26)", doc="pull to q_ref, Table 3.1")
    mu_r: float = param(1.5, unit="m", gt=0, symbol="mu_r (3.26)", doc="spring rest length, Table 3.1")
    vicinity_m: float = param(1.0, unit="m", gt=0, symbol="delta (3.15)",
                              doc="sensors within this (x-y) are in N_rj for (3.27), Sec. 3.2.5")
    threshold_db: float = param(-70.0, unit="dBW", symbol="v (3.29)", doc="reward threshold, Table 3.1")
    reduce: str = param("mean", choices=("mean", "sum"), doc="neighbours' term of (3.31) (docs/relays.md)")
    height_m: float = param(1.0, unit="m", gt=0, doc="flight height above the obstacles (chosen)")
    takeoff_s: float = param(3.0, unit="s", gt=0, doc="minimum-jerk climb to the height")
    deploy_at_s: float = param(4.0, unit="s", ge=0, doc="bus time the deployment starts (every relay is up)")
    deploy_s: float = param(4.0, unit="s", gt=0, doc="length of the deployment, Sec. 3.2.5 (~4 s)")
    learn: bool = param(True, doc="false: the hold baseline, no Algorithm 3.2: the deployment's (3.26) "
                                  "goes on to the end (q_ref kept, k4 = 0 without one)")
    learn_period_s: float = param(0.25, unit="s", gt=0, doc="Algorithm 3.2 is called this often, Sec. 3.2.5")
    settle_s: float = param(0.2, unit="s", gt=0, doc="a table not arrived this long after it was sent is lost")
    max_total_thrust_n: float | None = param(None, unit="N", gt=0, symbol="4 f_max",
                                             doc="thrust of normalized command 1 (default: the vehicle's)")

    def __post_init__(self) -> None:
        if self.relay in self.springs or self.relay in self.learn_with:
            raise ParamError("springs", f"{self.relay!r} cannot be its own neighbour")
        if self.settle_s >= self.learn_period_s:
            raise ParamError("settle_s", "must be shorter than learn_period_s")


class LearningRelay:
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
        self.tx, self.rx = tx_key(p.relay), rx_key(p.relay)
        self.state_key = mission_state_key(context.name)
        self.publishes = (self.flight.in_key, self.tx, self.state_key)
        self.subscribes = {**self.bodies.subscribes, **self.rss.subscribes, self.flight.out_key: None,
                           self.rx: PayloadRx.decode}
        self.deploy_us = round(p.deploy_at_s * 1e6)
        self.learn_us = self.deploy_us + round(p.deploy_s * 1e6)
        self.period_us = round(p.learn_period_s * 1e6)
        if self.period_us % step or self.learn_us % step:
            raise ParamError("learn_period_s", f"must be a multiple of the bus step ({step} us)")
        self.learner = RelayLearner(p.eta, p.gamma, p.w, context.rng("learning"), p.reduce)
        self.ledger = ExchangeLedger(tuple(sorted(p.learn_with)), max(1, round(p.settle_s * 1e6 / step)))
        self.q_ref: np.ndarray | None = None if p.deploy_reference is None else np.array(p.deploy_reference)
        self.rewards: list[float] = []
        self.states = np.zeros(4, int)
        self.no_sensor_calls = 0
        self.actions = np.zeros(len(ACTIONS), int)
        self.refs_clamped = 0
        self.ref_outside_m = 0.0  # largest x-y distance of a learned q_ref outside the workspace (0 by the clamp)
        self.outside_m = 0.0  # largest x-y distance of the relay outside the workspace
        self.message_id = 0
        self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", LearningRecord)

    def _acceleration(self, info: StepInfo) -> np.ndarray | None:
        p, t = self.p, info.t_us
        if not self.flight.flying or not self.bodies.ready() or t < self.deploy_us:
            return None
        me = self.bodies.get(p.relay)
        self.outside_m = max(self.outside_m, outside_distance(me.position, self.workspace))
        neighbours = [self.base_position if n == p.base else self.bodies.position(n) for n in p.springs]
        if t < self.learn_us or not p.learn:  # initial deployment, Sec. 3.2.5 (to the end: hold)
            return spring_acceleration(me.position, me.velocity, neighbours, self.q_ref, self.gains,
                                       k4=None if self.q_ref is not None else 0.0)
        if (t - self.learn_us) % self.period_us == 0:
            self._learn(info, me.position)
        return spring_acceleration(me.position, me.velocity, neighbours, self.q_ref, self.gains)

    def _learn(self, info: StepInfo, position: np.ndarray) -> None:
        """One call of Algorithm 3.2 and the exchange of Q-bar."""
        p = self.p
        near = [math.hypot(*(self.bodies.position(s)[:2] - position[:2])) <= p.vicinity_m for s in p.sensors]
        rss_rj, x = antenna_state(sensor_aggregate(sensor_rss(self.rss.report, p.sensors), near))
        rho = reward(rss_rj, p.threshold_db)
        tables = self.ledger.take()
        if not any(near):  # no sensor in the vicinity: no state of (3.28), the relay holds
            u = self.learner.learn(None, rho, tables)
            self.no_sensor_calls += 1
            if self.q_ref is None:  # r1 after a k4 = 0 deployment: hold where it is (inside W)
                self.q_ref = reference_position(position, ACTIONS.index("stay"), p.delta_l, self.workspace)
        else:
            u = self.learner.learn(x, rho, tables)
            free = reference_position(position, u, p.delta_l)
            self.q_ref = reference_position(position, u, p.delta_l, self.workspace)
            self.refs_clamped += bool(np.any(free != self.q_ref))
            self.states[x] += 1
            self.actions[u] += 1
        self.rewards.append(rho)
        self.ref_outside_m = max(self.ref_outside_m, outside_distance(self.q_ref, self.workspace))
        for dst in self.ledger.neighbours:
            payload = encode_table(self.learner.t - 1, self.learner.q_bar)
            self.context.publish(self.tx, PayloadTx(self.message_id, dst, Medium.RF, payload,
                                                    reliable=False).encode())
            self.message_id += 1
        self.ledger.record_sent(info.step, len(self.ledger.neighbours))
        row = LearningRecord(info.t_us / 1e6, self.learner.t - 1, NO_SENSOR if u is None else x + 1, rss_rj, rho,
                             HOLD if u is None else u + 1,
                             float(self.q_ref[0]), float(self.q_ref[1]), len(tables))
        self.context.defer(functools.partial(self.series.write_record, row))
        self.context.publish(self.state_key, MissionState(
            info.t_us, "relays", f"{self.flight.phase.name}/{'hold' if u is None else ACTIONS[u]}", record_dict(row),
            {"q_ref": (row.q_ref_x_m, row.q_ref_y_m, p.height_m)}).encode())

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self.bodies.update(inbox)
        self.rss.update(inbox)
        for rx in inbox.values(self.rx):
            self.ledger.receive(rx.src, rx.payload)
        u = self._acceleration(info)
        frames = self.flight.step(info.t_us, inbox.payload(self.flight.out_key), self.bodies.get(self.p.relay), u)
        if frames:
            self.context.publish(self.flight.in_key, frames)

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        learned = len(self.rewards)
        return {
            "relay": self.p.relay,
            "w": self.p.w,
            "phase": self.flight.phase.name.lower(),
            "learning_steps": learned,
            "reward_fraction": round(float(np.mean(self.rewards)) / 100.0, 4) if learned else None,
            "learn": self.p.learn,
            "states": {**{f"antenna_{k + 1}": int(n) for k, n in enumerate(self.states)},
                       "no_sensor": self.no_sensor_calls},
            "actions": {a: int(n) for a, n in zip(ACTIONS, self.actions)},
            "q_exchange": {"sent": self.ledger.sent, "received": self.ledger.delivered,
                           "expected": self.ledger.settled(info.step), "lost": self.ledger.lost(info.step),
                           "rejected": self.ledger.rejected},
            "q_max": round(float(self.learner.q.max()), 4),
            "q_refs_clamped": self.refs_clamped,
            "max_q_ref_outside_workspace_m": round(self.ref_outside_m, 4),
            "max_outside_workspace_m": round(self.outside_m, 4),
            "refused_commands": self.flight.refused,
        }

    def close(self) -> None:
        self.series.close()


def outside_distance(position: np.ndarray, workspace: tuple[float, ...]) -> float:
    """x-y distance of ``position`` outside the workspace (x_min, x_max, y_min, y_max, ...), m; 0 inside."""
    x0, x1, y0, y1 = workspace[:4]
    dx = max(x0 - position[0], 0.0, position[0] - x1)
    dy = max(y0 - position[1], 0.0, position[1] - y1)
    return float(math.hypot(dx, dy))


def create(context: ParticipantContext) -> LearningRelay:
    return LearningRelay(context)
