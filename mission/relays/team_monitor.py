"""Connectivity figures of a several-relays run (Sec. 3.2.5, Fig. 3.8).

Observes the channel's ``net/graph`` (3.22)-(3.24) and the bodies' ``state/<name>`` and,
from ``start_s`` (the end of the relays' deployment, when the sensors set off and the
learning starts) to the end, records at every step the relative connectivity index c
(3.24), how many sensors are in the base station's component, and the closest approach of
any two relays. Writes ``<name>.csv`` (:class:`mission.relays.records.TeamRecord`) every
``every_s`` for the Fig. 3.8 plot (:mod:`mission.relays.fig_3_8`) and the summary entry,
and, with ``plots``, the run's figure ``<name>_connectivity`` (:mod:`mission.relays.team_plots`:
the team's paths every ``every_s`` from the first step every body is known, and c).
"""

from __future__ import annotations

import functools
import itertools
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import GRAPH_KEY
from bridge.schemas.keys import state as state_key
from bridge.schemas.net import GraphReport
from bridge.schemas.state import BodyState
from bridge.timeseries import TimeSeriesWriter
from mission.relays.obstacles import load_world
from mission.relays.records import TeamRecord

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the team monitor."""

    sensors: tuple[str, ...] = param(ref="body", doc="the ground sensors")
    relays: tuple[str, ...] = param(ref="body", doc="the aerial relays")
    base: str = param("base", ref="body", doc="the base station's radio node")
    start_s: float = param(8.0, unit="s", ge=0, doc="bus time the figures start (end of the deployment)")
    every_s: float = param(0.1, unit="s", gt=0, doc="period of the CSV rows and of the figure's path points")
    world: str = param("fig_3_5", doc="world of obstacles and targets drawn under the paths (as the controllers')")
    plots: bool = param(True, doc="write the figure <name>_connectivity (paths and c)")


def sensors_connected(graph: GraphReport, base: str, sensors: tuple[str, ...]) -> int:
    """Number of sensors in the base station's connected component."""
    index = {n: i for i, n in enumerate(graph.nodes)}
    label = graph.labels[index[base]]
    return int(sum(graph.labels[index[s]] == label for s in sensors))


class TeamMonitor:
    """The run's connectivity figures (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.keys = {r: state_key(r) for r in p.relays}
        self.sensor_keys = {s: state_key(s) for s in p.sensors}
        self.subscribes = {GRAPH_KEY: GraphReport.decode,
                           **{k: BodyState.decode for k in (*self.keys.values(), *self.sensor_keys.values())}}
        self.publishes = ()
        self.start_us = round(p.start_s * 1e6)
        self.every = max(1, round(p.every_s * 1e6 / context.step_us))
        self.c: list[float] = []
        self.connected: list[int] = []
        self.relay_gap = np.inf
        self.relays: dict[str, BodyState] = {}
        self.sensors: dict[str, BodyState] = {}
        self.c_t_s: list[float] = []  # sim time of each entry of c
        self.paths: dict[str, list[np.ndarray]] = {n: [] for n in (*p.sensors, *p.relays)}  # the figure's
        self.world = load_world(p.world) if p.plots else None  # an unknown world: refused at the start
        self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", TeamRecord)

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        graph = inbox.latest(GRAPH_KEY)
        for name, key in self.keys.items():
            self.relays[name] = inbox.latest(key, self.relays.get(name))
        for name, key in self.sensor_keys.items():
            self.sensors[name] = inbox.latest(key, self.sensors.get(name))
        if self.p.plots and info.step % self.every == 0:
            self._add_path_points()
        if graph is None or graph.t_us < self.start_us:
            return
        n = sensors_connected(graph, self.p.base, self.p.sensors)
        self.c.append(float(graph.index))
        self.c_t_s.append(graph.t_us / 1e6)
        self.connected.append(n)
        if len(self.relays) == len(self.keys):
            for a, b in itertools.combinations(self.relays.values(), 2):
                self.relay_gap = min(self.relay_gap, float(np.linalg.norm(a.position - b.position)))
        if (len(self.c) - 1) % self.every == 0:
            row = TeamRecord(graph.t_us / 1e6, (graph.t_us - self.start_us) / 1e6, float(graph.index), n)
            self.context.defer(functools.partial(self.series.write_record, row))

    def _add_path_points(self) -> None:
        states = {**self.relays, **self.sensors}
        if all(states.get(n) is not None for n in self.paths):
            for n, points in self.paths.items():
                points.append(np.array(states[n].position, dtype=float))

    def _write_figure(self) -> None:
        try:
            from mission.relays.team_plots import write_team_figure  # matplotlib only when plotting

            write_team_figure(Path(self.context.out_dir), self.context.name, self.world,
                              {n: np.array(v) for n, v in self.paths.items()}, tuple(self.p.relays),
                              np.array(self.c_t_s), np.array(self.c), np.array(self.connected),
                              len(self.p.sensors), self.p.start_s, self.context.plot_format)
        except Exception:  # a figure must not lose the run's summary
            log.exception("team figure failed")

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        if self.p.plots and self.c and all(self.paths.values()):
            self._write_figure()
        if not self.c:
            return {"steps": 0}
        c, n = np.array(self.c), np.array(self.connected)
        total = len(self.p.sensors)
        return {
            "steps": len(c),
            "duration_s": round(len(c) * self.context.step_us / 1e6, 3),
            "c_mean": round(float(c.mean()), 5),
            "c_std": round(float(c.std()), 5),
            "c_min": round(float(c.min()), 5),
            "connected_fraction": round(float(np.mean(c >= 1.0 - 1e-9)), 5),
            "sensors_connected_mean": round(float(n.mean()), 5),
            "sensors_connected_min": int(n.min()),
            "fraction_3_or_4_connected": round(float(np.mean(n >= total - 1)), 5),
            "min_relay_relay_distance_m": round(self.relay_gap, 4) if np.isfinite(self.relay_gap) else None,
        }

    def close(self) -> None:
        self.series.close()


def create(context: ParticipantContext) -> TeamMonitor:
    return TeamMonitor(context)
