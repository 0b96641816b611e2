"""The coalition planner participant: choose the team for a task at t = 0 and publish it.

It reads the capability vectors declared for the vehicles of the scenario (``agents``,
body name -> resource -> amount, (5.7)) and the task's requirements (``requires``, (5.6)),
runs Algorithm 5.2 (or the MILP optimum, ``method = "optimal"``), and publishes a
:class:`bridge.schemas.coalition.CoalitionAssignment` on ``mission/coalition`` at step 0.
The mission participants learn from it whether they are staffed
(:mod:`mission.coalition.staffed`, :class:`mission.coalition.membership.CoalitionGate`).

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
from dataclasses import dataclass

from bridge.params import PARAM_KEY, ParamError, Spec, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.coalition import COALITION_KEY, CoalitionAssignment
from mission.coalition.fleet import problem_from_tables
from mission.coalition.model import CoalitionInputError, InfeasibleTask, Problem
from mission.coalition.solution import Solution, heuristic, optimum

log = logging.getLogger(__name__)
NODE_LIMIT = 20_000  # branch-and-bound nodes per MILP stage (a fleet of tens of vehicles needs a few)


@dataclass(frozen=True)
class Params:
    """What the scenario sets (see the module docstring)."""

    requires: dict = param(doc="w^tau (5.6): resource = amount the task needs, every amount > 0")
    agents: dict = param(doc="w^{a_i} (5.7): vehicle body = { resource = amount } (a missing resource is 0; "
                         "one the task does not require is ignored)")
    task: str = param("task", doc="name of the task")
    method: str = param("heuristic", choices=("heuristic", "optimal"),
                        doc="Algorithm 5.2, or the minimum-cardinality coalition (MILP)")
    plots: bool = param(True, doc="write the figure <name>_coalition (the chosen team, Fig. 5.3(d))")
    # derived from `agents`, so that the scenario loader checks every name is a body
    vehicles: tuple = dataclasses.field(init=False, default=(), metadata={
        PARAM_KEY: Spec(ref="body", doc="the candidate vehicles (keys of agents)")})

    def __post_init__(self) -> None:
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


class Planner:
    """Publishes the coalition once, at step 0."""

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

    def finish(self, info: StepInfo, inbox) -> dict:
        s, p = self.solution, self.solution.problem
        if self.p.plots:
            try:
                from mission.coalition.figures import write_coalition_figure  # matplotlib only when plotting
                write_coalition_figure(s, self.p.task, self.context.out_dir, self.context.name,
                                       self.context.plot_format)
            except Exception:  # a figure must not lose the run's summary
                log.exception("coalition figure failed")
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


def create(context: ParticipantContext) -> Planner:
    return Planner(context)
