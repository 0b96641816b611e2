"""The full mission's monitor: the timeline of phases and decisions and the end-to-end figures.

``mission.team.timeline`` listens to the planner's roles (``mission/coalition/roles``), to
every phase's events (``mission/*/phase``), to the channel's RF graph (``net/graph``) and to
every body's ground-truth state (``state/*``) and writes, into summary.json:

* ``timeline``: every decision (the coalition and roles of revision 0, each re-plan with its
  reason and the vehicles lost) and every phase event, with its bus time ``t_s``;
* ``phases``: per phase participant, when it started and ended and the detail of its last
  event (the phase's own metrics: placement error, bytes uploaded, ...);
* the end-to-end figures: ``outcome`` and its ``reason`` (``delivered``: true when data
  reached the base, so that ``skyground trials`` counts the seeds that did); ``t_delivered_s`` and
  ``bytes_delivered`` (from the mule phase's ``done``); ``c_min_deployed``, the smallest
  relative connectivity index (3.24) of the team (the base, the sensor and the relays of the
  current revision) from the sensing phase's start to the end of the run, with its mean and
  ``c_one_fraction_deployed``, the fraction of those graph reports with c = 1, and
  ``c_one_from_s``, the bus time from which c stayed 1 to the end; ``collisions``,
  the approaches of two bodies closer than ``collision_distance_m`` (centre to centre).

It is an observer, not a team member: the collisions come from the ground-truth state keys,
which no vehicle of the team can read. With ``plots`` it draws ``<name>_map``
(:mod:`mission.team.map_figure`).
"""

from __future__ import annotations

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
from bridge.schemas.team import ROLES_KEY, PhaseEvent, RoleAssignment, phase_key
from mission.team.measures import CollisionCounter, team_connectivity_index

log = logging.getLogger(__name__)
SENSING, MULE, LIFT, RELAY = "sensor", "mule", "lift", "relay"


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the full mission's monitor."""

    base: str = param("base", ref="body", doc="the base station's radio node (one end of the team's graph)")
    collision_distance_m: float = param(0.3, unit="m", gt=0, doc="two bodies whose centres come closer "
                                        "than this collide (docs/full-mission.md)")
    every_s: float = param(0.1, unit="s", gt=0, doc="period of the map's path points")
    links_every_s: float = param(1.0, unit="s", gt=0, doc="period of the RF links drawn on the map")
    world: str = param("fig_3_5", doc="obstacles and regions drawn on the map: a world of "
                       "mission/relays/worlds or a TOML path")
    plots: bool = param(True, doc="write the figure <name>_map (map and timeline)")


@dataclass
class Phase:
    """What one phase participant reported."""

    participant: str
    phase: str
    started_s: float | None = None
    ended_s: float | None = None
    event: str = ""  # its last event
    detail: dict | None = None
    starts: int = 0

    def to_json(self) -> dict:
        duration = (None if self.started_s is None or self.ended_s is None
                    else round(self.ended_s - self.started_s, 6))
        return {"phase": self.phase, "started_s": self.started_s, "ended_s": self.ended_s, "event": self.event,
                "duration_s": duration, "starts": self.starts, "detail": self.detail or {}}


class Timeline:
    """The monitor (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        self.subscribes = {ROLES_KEY: RoleAssignment.decode, phase_key.any: PhaseEvent.decode,
                           GRAPH_KEY: GraphReport.decode, state_key.any: BodyState.decode}
        self.publishes = ()
        self.every = max(1, round(p.every_s * 1e6 / context.step_us))
        self.links_every = max(1, round(p.links_every_s * 1e6 / context.step_us))
        self.assignment: RoleAssignment | None = None
        self.timeline: list[dict] = []
        self.phases: dict[str, Phase] = {}
        self.states: dict[str, BodyState] = {}
        self.collisions = CollisionCounter(p.collision_distance_m)
        self.deployed_s: float | None = None
        self.c: list[tuple[float, float]] = []  # (t_s, team index) while deployed
        self.paths: dict[str, list[tuple[float, ...]]] = {}
        self.kinds: dict[str, int] = {}
        self.links: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t_s, from xy, to xy)

    # -- decisions and phases -----------------------------------------------------------
    def _roles(self, a: RoleAssignment) -> None:
        if self.assignment is not None and a.revision <= self.assignment.revision:
            return
        what = "coalition" if self.assignment is None else "re-plan"
        self.assignment = a
        self.timeline.append({"t_s": round(a.t_s, 6), "what": what, "revision": a.revision, "reason": a.reason,
                              "feasible": a.feasible, "members": list(a.members), "lost": dict(a.lost),
                              "roles": {r.name: r.vehicle for r in a.roles}})

    def _phase(self, participant: str, e: PhaseEvent) -> None:
        phase = self.phases.setdefault(participant, Phase(participant, e.phase))
        phase.phase, phase.event, phase.detail = e.phase, e.event, dict(e.detail)
        if e.event == "started":
            phase.starts += 1
            phase.started_s = e.t_s if phase.started_s is None else phase.started_s
            phase.ended_s = None
            if e.phase == SENSING and self.deployed_s is None:
                self.deployed_s = e.t_s
        else:
            phase.ended_s = e.t_s
        self.timeline.append({"t_s": round(e.t_s, 6), "what": "phase", "participant": participant,
                              "phase": e.phase, "event": e.event, "detail": dict(e.detail)})

    def _team(self) -> list[str]:
        a = self.assignment
        if a is None or not a.feasible:
            return [self.p.base]
        return [self.p.base, *(r.vehicle for r in a.of_kind(SENSING)), *(r.vehicle for r in a.of_kind(RELAY))]

    # -- the SDK's calls ----------------------------------------------------------------
    def step(self, info: StepInfo, inbox: Inbox) -> None:
        for a in inbox.values(ROLES_KEY):
            self._roles(a)
        for item in inbox.get(phase_key.any):
            self._phase(item.key.split("/")[1], item.value)
        for item in inbox.get(state_key.any):
            name = item.key.split("/", 1)[1]
            self.states[name] = item.value
            self.kinds.setdefault(name, int(item.value.kind))
        if self.states:
            self.collisions.observe({n: s.position for n, s in self.states.items()})
        if self.p.plots and info.step % self.every == 0:
            for name, s in self.states.items():
                self.paths.setdefault(name, []).append((info.t_s, *map(float, s.position)))
        graph = inbox.latest(GRAPH_KEY)
        if graph is None:
            return
        if self.deployed_s is not None and graph.t_us * 1e-6 >= self.deployed_s:
            self.c.append((graph.t_us * 1e-6, team_connectivity_index(graph, self._team())))
        if self.p.plots and info.step % self.links_every == 0:
            self._add_links(graph)

    def _add_links(self, graph: GraphReport) -> None:
        nodes = graph.nodes
        for i, j in np.argwhere(np.triu(graph.matrix, 1)):
            a, b = self.states.get(nodes[i]), self.states.get(nodes[j])
            if a is not None and b is not None:
                self.links.append((graph.t_us * 1e-6, a.position[:2].copy(), b.position[:2].copy()))

    def _outcome(self) -> tuple[str, str]:
        a = self.assignment
        if a is None:
            return "no plan", "the planner published no roles"
        mule = next((p for p in self.phases.values() if p.phase == MULE and p.event == "done"), None)
        if mule is not None and (mule.detail or {}).get("bytes_delivered", 0) > 0:  # the goal, whatever came after
            after = "" if a.feasible else f"; then revision {a.revision}: {a.reason}"
            return "delivered", f"{mule.detail['bytes_delivered']} bytes at the base{after}"
        if not a.feasible:
            return "infeasible", a.reason
        failed = [p for p in self.phases.values() if p.event == "failed"]
        if failed:
            return "failed", f"{failed[0].participant}: {(failed[0].detail or {}).get('reason', 'no reason given')}"
        open_ = sorted(p.participant for p in self.phases.values() if p.event != "done")
        return "incomplete", f"not done: {', '.join(open_)}" if open_ else "no mule phase delivered data"

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        self.step(info, inbox)
        if self.p.plots and self.paths:
            self._write_figure(info.t_s)
        outcome, reason = self._outcome()
        mule = next((p for p in self.phases.values() if p.phase == MULE and p.event == "done"), None)
        lift = next((p for p in self.phases.values() if p.phase == LIFT and p.event == "done"), None)
        c = [v for _, v in self.c]
        col = self.collisions
        return {
            "outcome": outcome, "reason": reason, "delivered": outcome == "delivered",
            "timeline": self.timeline,
            "replans": sum(1 for e in self.timeline if e["what"] == "re-plan"),
            "phases": {name: p.to_json() for name, p in sorted(self.phases.items())},
            "t_delivered_s": None if mule is None else mule.detail.get("t_delivered_s"),
            "bytes_delivered": 0 if mule is None else mule.detail.get("bytes_delivered", 0),
            "placement_error_m": None if lift is None else lift.detail.get("error_m"),
            "deployed_from_s": self.deployed_s,
            "c_min_deployed": round(min(c), 6) if c else None,
            "c_mean_deployed": round(float(np.mean(c)), 6) if c else None,
            "c_one_fraction_deployed": round(float(np.mean(np.isclose(c, 1.0))), 4) if c else None,
            "c_one_from_s": _connected_from(self.c),
            "collisions": col.count, "collision_distance_m": self.p.collision_distance_m,
            "collision_pairs": [[a, b, n] for (a, b), n in sorted(col.pairs.items())],
            "closest_approach_m": round(col.closest_m, 4) if np.isfinite(col.closest_m) else None,
            "closest_pair": list(col.closest_pair) if col.closest_pair else None,
        }

    def _write_figure(self, end_s: float) -> None:
        try:
            from mission.team.map_figure import read_world, write_map  # matplotlib only when plotting

            paths = {n: np.array(v) for n, v in self.paths.items()}
            write_map(Path(self.context.out_dir), self.context.name, read_world(self.p.world), paths, self.kinds,
                      self.links, [p.to_json() | {"participant": n} for n, p in sorted(self.phases.items())],
                      [e for e in self.timeline if e["what"] != "phase"], self.c, end_s, self.context.plot_format,
                      self.context.scenario)
        except Exception:  # a figure must not lose the run's summary
            log.exception("full-mission map failed")


def _connected_from(c: list[tuple[float, float]]) -> float | None:
    """The first time of the last run of c = 1 reaching the end of ``c`` ((t_s, c) pairs), s; None if it ends below 1."""
    start = None
    for t, value in reversed(c):
        if not np.isclose(value, 1.0):
            break
        start = t
    return None if start is None else round(start, 6)


def create(context: ParticipantContext) -> Timeline:
    return Timeline(context)
