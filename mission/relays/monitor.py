"""Monitor of a relays run: the mission's figures from the exact states, at every step.

Not a controller: it observes ``state/<name>`` (ground truth, as a lab's evaluation would
use the best available record), the channel's ``net/graph`` (3.22)-(3.24) and the payloads
delivered to the base station (``net/rx/<base>``), and writes ``<name>.csv`` and, at
finish, the summary (:func:`mission.relays.summary.summarize`) and the Fig. 3.3 plots
(:mod:`mission.relays.plots`). Mission time 0 is the first step at which the relay is at
its height, the rule the controllers start on.

Every ``WORLD_PERIOD_S`` of sim time it publishes the world on ``mission/<name>/state``
(:class:`bridge.schemas.mission_state.MissionState`: the obstacles as prisms, the target
centres as points, whether the mission runs and the connectivity index), for the recording
and the live view; a viewer that connects late gets it within that period.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.inbox import Inbox
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import GRAPH_KEY, mission_state_key, rx_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.mission_state import MissionState, Prism
from bridge.schemas.net import GraphReport, PayloadRx
from bridge.schemas.state import BodyState
from bridge.timeseries import TimeSeriesWriter
from mission.relays.obstacles import load_world
from mission.relays.summary import Record, summarize

log = logging.getLogger(__name__)
WORLD_PERIOD_S = 0.5  # how often the world goes out on mission/<name>/state


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the monitor."""

    sensors: tuple[str, ...] = param(ref="body", doc="the ground sensors")
    relays: tuple[str, ...] = param(ref="body", doc="the aerial relays")
    base: str = param("base", ref="body", doc="the base station's radio node")
    world: str = param("fig_3_3", doc="world of obstacles and targets (as the controllers')")
    relay_height_m: float = param(1.0, unit="m", gt=0, doc="relay height: mission time 0 when reached")
    start_tolerance_m: float = param(0.05, unit="m", gt=0, doc="as the controllers' start rule")
    delta_r: float = param(1.0, unit="m", gt=0, symbol="delta_r", doc="relay coverage radius (Def. 3.3)")
    d_osens: float = param(0.4, unit="m", gt=0, symbol="d_osens", doc="a target is sensed within this of its centre")
    footprint_radius_m: float = param(0.0716, unit="m", ge=0, doc="circle around a sensor platform (clearances)")
    plots: bool = param(True, doc="write the PNG figures")


class Monitor:
    """The run's figures (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.world = load_world(p.world)
        self.names = (*p.sensors, *p.relays)
        self.keys = {n: state_key(n) for n in self.names}
        self.rx = rx_key(p.base)
        self.state_key = mission_state_key(context.name)
        self.publishes = (self.state_key,)
        self.world_period = max(1, round(WORLD_PERIOD_S * 1e6 / context.step_us))
        self.prisms = {o.name: Prism(tuple(map(tuple, o.vertices.tolist())), o.height_m) for o in self.world.obstacles}
        self.targets = {t.name: (float(t.centre[0]), float(t.centre[1]), 0.0) for t in self.world.targets}
        self.subscribes = {**{k: BodyState.decode for k in self.keys.values()},
                           GRAPH_KEY: GraphReport.decode, self.rx: PayloadRx.decode}
        self.states: dict[str, BodyState] = {}
        self.record = Record(p.sensors, p.relays)
        columns = ["t_s", "mission", "c"] + [f"{n}_{a}_m" for n in self.names for a in "xyz"]
        columns += [f"d_{r}_{s}_m" for r in p.relays for s in p.sensors]
        self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", columns)
        self.graph: GraphReport | None = None

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        p = self.p
        for name, key in self.keys.items():
            self.states[name] = inbox.latest(key, self.states.get(name))
        self.graph = inbox.latest(GRAPH_KEY, self.graph)
        for rx in inbox.values(self.rx):
            self.record.delivered(rx)
        if info.step % self.world_period == 0:
            self._publish_world(info)
        if len(self.states) < len(self.names) or any(s is None for s in self.states.values()):
            return
        t_us = self.states[p.sensors[0]].t_us
        relays_up = all(self.states[r].position[2] >= p.relay_height_m - p.start_tolerance_m for r in p.relays)
        if self.record.start_us is None and relays_up:
            self.record.start_us = t_us
        sensors = np.array([self.states[s].position for s in p.sensors])
        relays = np.array([self.states[r].position for r in p.relays])
        c = None if self.graph is None else float(self.graph.index)
        self.record.add(t_us, sensors, relays, c)
        distances = np.hypot(*(relays[:, None, :2] - sensors[None, :, :2]).transpose(2, 0, 1)).ravel()
        row = (t_us / 1e6, self.record.start_us is not None, c, *np.concatenate((sensors, relays)).ravel(),
               *distances)
        self.context.defer(functools.partial(self.series.write, [float(v) if isinstance(v, np.floating) else v
                                                                 for v in row]))

    def _publish_world(self, info: StepInfo) -> None:
        running = self.record.start_us is not None
        c = None if self.graph is None else float(self.graph.index)
        self.context.publish(self.state_key, MissionState(
            info.t_us, "relays", "MISSION" if running else "WAITING", {"mission": running, "c": c},
            self.targets, self.prisms).encode())

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        p = self.p
        summary = summarize(self.record, self.world, p.delta_r, p.d_osens, p.footprint_radius_m)
        if p.plots and self.record.t_us:
            try:
                self.series.close()
                from mission.relays.plots import write_plots  # matplotlib only when plotting
                marks = {k: v["first_sensed_s"] for k, v in summary.get("targets", {}).items()
                         if v["first_sensed_s"] is not None}
                paths = write_plots(self.record, self.world, p.delta_r, p.d_osens,
                                    Path(self.context.out_dir), self.context.name, marks,
                                    self.context.plot_format)
                summary["plots"] = [path.name for path in paths]
            except Exception:  # a plotting failure must not lose the summary
                log.exception("relays plots failed")
        return summary

    def close(self) -> None:
        self.series.close()


def create(context: ParticipantContext) -> Monitor:
    return Monitor(context)
