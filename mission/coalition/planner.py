"""The coalition planner participant: choose the team for a task at t = 0 and publish it.

Two ways to state the fleet's capabilities:

- **declared** (``requires`` and ``agents``): the capability vectors written in the
  scenario (body name -> resource -> amount, (5.7)) and the task's requirements (5.6);
  it runs Algorithm 5.2 (or the MILP optimum, ``method = "optimal"``) and publishes a
  :class:`bridge.schemas.coalition.CoalitionAssignment` on ``mission/coalition`` at step 0.
  The mission participants learn from it whether they are staffed
  (:mod:`mission.coalition.staffed`, :class:`mission.coalition.membership.CoalitionGate`).
- **derived** (``roles``): the vectors computed from the vehicles' and the channel's own
  parameters (:mod:`mission.coalition.capabilities`; the scenario loader hands the planner
  every other participant's table in ``others``), the task decomposed into roles
  (:mod:`mission.coalition.roles`). At step 0 it publishes the coalition on
  ``mission/coalition`` and a :class:`bridge.schemas.team.RoleAssignment` on
  ``mission/coalition/roles``; then it watches every vehicle's MAVLink telemetry
  (:class:`mission.coalition.watch.LossWatch`) and, when a member is lost, publishes the
  next revision: the team kept, the lost roles refilled from the vehicles left, or
  ``feasible = False`` with the reason no coalition can. ``mission/<p>/phase`` events tell
  it which members are done (their phase: ``lift``, ``relay`` for relays and the sensor,
  ``mule``, or the phase named as the role's kind), and those keep their roles.

The problem is checked when the scenario loads: a fleet breaking (5.9)/(5.10), an agent
that is not a body of the scenario, or a task no coalition can execute (Proposition 5.2)
stops the run before step 0 with one line (exit 2): there is no team to fly.

The planner orders the resources and the agents by name before it solves. The in-process
bus hands it ``requires`` and ``agents`` in the scenario's order, the multi-process bus with
sorted keys (its parameters travel as JSON, ``RunnerConfig.to_json``); with ties (two agents
with the same vector, two resources with the same requirement) Algorithm 5.2 and the MILP
then pick different, equally good agents. Sorted by name, the team is the same on both buses.

At the end it draws the coalition, ``<name>_coalition`` (:mod:`mission.coalition.figures`).
"""

from __future__ import annotations

import dataclasses
import logging
import typing
from dataclasses import dataclass

from bridge.params import PARAM_KEY, ParamError, Spec, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import SchemaError
from bridge.schemas.coalition import COALITION_KEY, CoalitionAssignment
from bridge.schemas.team import ROLES_KEY, PhaseEvent, phase_key
from mission.coalition import roles as team_roles
from mission.coalition.capabilities import CapabilityError, bodies, capabilities
from mission.coalition.fleet import problem_from_tables
from mission.coalition.model import CoalitionInputError, InfeasibleTask, Problem
from mission.coalition.solution import Solution, heuristic, optimum
from mission.coalition.watch import BATTERY_MIN, SILENCE_S, LossWatch

log = logging.getLogger(__name__)
NODE_LIMIT = team_roles.NODE_LIMIT  # branch-and-bound nodes per MILP stage (a fleet of tens of vehicles needs a few)
PHASE_OF_KIND = {"lift": "lift", "relay": "relay", "sensor": "relay", "mule": "mule"}
PHASES_KEY = phase_key.any


@dataclass(frozen=True)
class Derived:
    """The derived problem of a ``roles`` planner: capability vectors, bodies, task, fleet, plan."""

    vectors: dict
    bodies: dict
    task: team_roles.Task
    fleet: tuple[str, ...]
    team: team_roles.Team


@dataclass(frozen=True)
class Params:
    """What the scenario sets (see the module docstring)."""

    requires: dict = param(default_factory=dict, doc="declared: w^tau (5.6), resource = amount the task "
                           "needs, every amount > 0")
    agents: dict = param(default_factory=dict, doc="declared: w^{a_i} (5.7): vehicle body = { resource = amount } "
                         "(a missing resource is 0; one the task does not require is ignored)")
    roles: dict = param(default_factory=dict, doc="derived: role kind (lift, relay, mule, sensor) = { its needs "
                        "and parameters } (mission.coalition.roles); the capabilities come from the models")
    others: dict = param(default_factory=dict, doc="set by the scenario loader: every other participant's "
                         "module and params (a value in the file is replaced)")
    task: str = param("task", doc="name of the task")
    method: str = param("heuristic", choices=("heuristic", "optimal"),
                        doc="Algorithm 5.2, or the minimum-cardinality coalition (MILP)")
    battery_min: float = param(BATTERY_MIN, ge=0, le=1, doc="derived: a member whose SYS_STATUS battery is "
                               "at or below this fraction is lost (PX4 BAT_CRIT_THR)")
    silence_s: float = param(SILENCE_S, unit="s", gt=0, doc="derived: a vehicle without HEARTBEAT this long is lost")
    plots: bool = param(True, doc="write the figure <name>_coalition (the chosen team, Fig. 5.3(d))")
    # derived from `agents` or the fleet, so that the scenario loader checks every name is a body
    vehicles: tuple = dataclasses.field(init=False, default=(), metadata={
        PARAM_KEY: Spec(ref="body", doc="the candidate vehicles (keys of agents, or the fleet's)")})
    scenario_field: typing.ClassVar[str] = "others"

    def __post_init__(self) -> None:
        if bool(self.roles) == bool(self.agents or self.requires):
            raise ParamError("roles", "set either roles (capabilities derived from the models) or requires "
                             "and agents (declared), not both nor neither")
        if self.roles:
            derived = self.derived()
            object.__setattr__(self, "vehicles", derived.fleet)
            return
        try:
            problem = self.problem()
        except CoalitionInputError as exc:
            raise ParamError("agents", str(exc)) from None
        if problem.uncovered():
            raise ParamError("requires", InfeasibleTask(problem).message)
        object.__setattr__(self, "vehicles", problem.agents)

    def problem(self) -> Problem:
        """The task and fleet with resources and agents ordered by name (the module docstring)."""
        return problem_from_tables(dict(sorted(self.requires.items())), dict(sorted(self.agents.items())),
                                   other_resources="ignore")

    def derived(self) -> Derived:
        """The capabilities, task and first plan of a ``roles`` planner (cached: parsed once)."""
        cached = self.__dict__.get("_derived")
        if cached is not None:
            return cached
        try:
            vectors = capabilities(self.others)
            found = bodies(self.others)
            task = team_roles.task_from_table(self.task, self.roles, found, vectors)
        except (CapabilityError, CoalitionInputError) as exc:
            raise ParamError("roles", str(exc)) from None
        fleet = tuple(sorted(n for n, b in found.items() if b.kind != "fixed"))
        if not fleet:
            raise ParamError("roles", "the scenario has no quadrotor or rover to form a team from")
        team = team_roles.form_team(task, vectors, found, fleet, self.method)
        if not team.assignment.feasible:
            raise ParamError("roles", team.assignment.reason)
        out = Derived(vectors, found, task, fleet, team)
        object.__setattr__(self, "_derived", out)
        return out


class Planner:
    """Publishes the coalition once, at step 0 (declared capabilities)."""

    publishes = (COALITION_KEY,)
    subscribes = ()

    def __init__(self, context: ParticipantContext) -> None:
        self.context, self.p = context, context.params
        problem = self.p.problem()
        # a node limit, never a time limit: the choice must not depend on the machine's load
        self.best, self.proven = optimum(problem, time_limit_s=None, node_limit=NODE_LIMIT)
        self.solution: Solution = heuristic(problem) if self.p.method == "heuristic" else self.best
        self.message = CoalitionAssignment(self.p.task, problem.agents, self.solution.names, True,
                                           self.solution.surplus, self.solution.heterogeneity)
        log.info("coalition for %s: %s", self.p.task, ", ".join(self.solution.names))

    def step(self, info: StepInfo, inbox) -> None:
        if info.step == 0:
            self.context.publish(COALITION_KEY, self.message.encode())

    def _figure(self, solution: Solution, relative: bool = False) -> None:
        if self.p.plots:
            try:
                from mission.coalition.figures import write_coalition_figure  # matplotlib only when plotting
                write_coalition_figure(solution, self.p.task, self.context.out_dir, self.context.name,
                                       self.context.plot_format, relative)
            except Exception:  # a figure must not lose the run's summary
                log.exception("coalition figure failed")

    def finish(self, info: StepInfo, inbox) -> dict:
        s, p = self.solution, self.solution.problem
        self._figure(s)
        return {
            "task": self.p.task,
            "method": self.p.method,
            "members": list(s.names),
            "left_out": [a for a in p.agents if a not in s.names],
            "capability_vector": {r: float(v) for r, v in zip(p.resources, s.vector)},
            "requirement": {r: float(v) for r, v in zip(p.resources, p.requirement)},
            "surplus": s.surplus,
            "heterogeneity": s.heterogeneity,
            "optimum_cardinality": self.best.cardinality,
            "optimum_proven": self.proven,
            "gap_agents": s.cardinality - self.best.cardinality,
        }


def flown(team: team_roles.Team) -> Solution:
    """The coalition the role holders form (they execute the task, (5.13): each covers its role)."""
    p = team.problem
    return Solution.of(p, [p.agents.index(m) for m in team.assignment.members])


def team_record(team: team_roles.Team) -> dict:
    """One revision as the summary keeps it: the roles, and the coalitions beside them."""
    a = team.assignment
    out = {"revision": a.revision, "t_s": a.t_s, "reason": a.reason, "feasible": a.feasible,
           "lost": dict(a.lost), "members": list(a.members), "roles": {r.name: r.vehicle for r in a.roles}}
    if team.heuristic is not None:
        out |= {"algorithm_5_2": list(team.heuristic.names), "optimum": list(team.optimum.names),
                "optimum_proven": team.proven, "released": list(team.released), "added": list(team.added)}
    return out


class RolePlanner(Planner):
    """Publishes the coalition and the roles at step 0, and a new revision at each loss."""

    def __init__(self, context: ParticipantContext) -> None:
        self.context, self.p = context, context.params
        self.derived = self.p.derived()
        self.team = self.derived.team
        self.solution = flown(self.team)
        self.message = CoalitionAssignment(self.p.task, self.derived.fleet, self.team.assignment.members, True,
                                           self.solution.surplus, self.solution.heterogeneity)
        ids = {n: self.derived.bodies[n].system_id for n in self.derived.fleet}
        self.watch = LossWatch(ids, self.p.battery_min, self.p.silence_s)
        self.publishes = (COALITION_KEY, ROLES_KEY)
        self.subscribes = {**self.watch.keys, PHASES_KEY: None}
        self.revisions = [self.team]
        self.done_phases: set[str] = set()
        log.info("roles for %s: %s", self.p.task,
                 ", ".join(f"{r.name} {r.vehicle}" for r in self.team.assignment.roles))

    def _phases(self, inbox) -> None:
        for item in inbox.get(PHASES_KEY):
            try:
                event = PhaseEvent.decode(item.payload)
            except SchemaError as exc:
                log.warning("ignoring %s from %s: %s", item.key, item.sender, exc)
                continue
            if event.event == "done":
                self.done_phases.add(event.phase)

    def _done_members(self) -> frozenset:
        current = self.team.assignment
        return frozenset(r.vehicle for r in current.roles
                         if {r.kind, PHASE_OF_KIND[r.kind]} & self.done_phases)

    def step(self, info: StepInfo, inbox) -> None:
        if info.step == 0:
            self.context.publish(COALITION_KEY, self.message.encode())
            self.context.publish(ROLES_KEY, self.team.assignment.encode())
        self._phases(inbox)
        done = self._done_members()
        new = self.watch.observe(inbox, info.t_us, done)
        current = self.team.assignment
        members_lost = {v: why for v, why in new.items() if v in current.members}
        if not members_lost or not current.feasible:
            return
        lost = {**current.lost, **self.watch.lost}
        reason = "; ".join(f"{v} ({current.role_of(v).name}) lost: {why}" for v, why in sorted(members_lost.items()))
        self.team = team_roles.replan(self.derived.task, self.derived.vectors, self.derived.bodies, current,
                                      lost, info.t_us * 1e-6, reason, self.p.method, done)
        self.revisions.append(self.team)
        self.context.publish(ROLES_KEY, self.team.assignment.encode())
        log.warning("re-plan %d: %s", self.team.assignment.revision, self.team.assignment.reason)

    def finish(self, info: StepInfo, inbox) -> dict:
        first = self.revisions[0]
        self._figure(self.solution, relative=True)  # kg, m, m/s side by side: in shares of w^tau
        p = first.problem
        return {
            "task": self.p.task,
            "method": self.p.method,
            "capabilities": {v: {r: c.to_json() for r, c in vec.items()} for v, vec in self.derived.vectors.items()},
            "roles_needed": {r.name: {res: n.amount for res, n in r.needs.items()} for r in self.derived.task.roles},
            "requirement": {r: float(v) for r, v in zip(p.resources, p.requirement)},
            "members": list(first.assignment.members),
            "left_out": [a for a in self.derived.fleet if a not in first.assignment.members],
            "surplus": self.solution.surplus,
            "heterogeneity": self.solution.heterogeneity,
            "optimum_cardinality": first.optimum.cardinality,
            "optimum_proven": first.proven,
            "gap_agents": first.heuristic.cardinality - first.optimum.cardinality,
            "revisions": [team_record(t) for t in self.revisions],
            "lost": dict(self.watch.lost),
            "feasible": self.team.assignment.feasible,
        }


def create(context: ParticipantContext) -> Planner:
    return RolePlanner(context) if context.params.roles else Planner(context)
