"""The full mission's task as roles; the team formed from derived capabilities; roles assigned.

**Roles.** The task is decomposed into the roles the mission needs (docs/coalition.md,
"Roles"), each with what its holder must have (the amounts of :mod:`mission.coalition.
capabilities`):

=========  =========================  ===========================================================
role       kind                       its holder needs
=========  =========================  ===========================================================
lifter     ``lift``                   flight >= 1 / HOVER_FRACTION; lift >= the load's mass +
                                      ``margin_kg`` (the load: the heaviest rover that could be
                                      the sensor, so whichever is chosen can be carried)
relay-k    ``relay`` (k = 1..count)   flight >= 1 / HOVER_FRACTION; radio >= ``range_m``
mule       ``mule``                   flight >= 1 / HOVER_FRACTION; an optical transceiver; radio
                                      >= ``range_m`` (default :data:`DEFAULT_MULE_RANGE_M`: it
                                      delivers to the base over RF)
sensor     ``sensor``                 ground >= ``speed_m_s``; sensing >= ``range_m``; with a
                                      mule, an optical transceiver (the mule's upload is an
                                      optical link, both ends need one)
=========  =========================  ===========================================================

**Task vector and capability matrix.** A member holds one role, so its amount of a
resource counts only as far as one role's need of it: W(i, j) = the largest need n_rj of a
role r for resource j with a_ij >= n_rj, else 0 (one amount when every role needing j needs
the same: flight's is the hover limit; radio's differ, a relay's ``range_m`` and the mule's).
That is (5.9) by construction, and w^tau_j (5.6) is the sum of the roles' needs of j
(flight: one per aerial role, so it counts the aerial roles).

**Team.** Algorithm 5.2 (or the MILP) forms the coalition C on that problem; then
``scipy.optimize.linear_sum_assignment`` gives each role one vehicle, minimising

    cost(i, role) = - sum_{j needed by role} a_ij / n_j  +  OUTSIDE [i not in C']

and refusing (cost FORBIDDEN) a vehicle short of any need of the role (between vehicles
that cover a role equally, a member of C is taken). The first term
prefers the vehicle with the largest margin over the role's needs; C' is C with every
vehicle whose row of W equals a member's (Algorithm 5.2's weights cannot tell them apart, so
the better of them may hold the role); OUTSIDE brings in another vehicle only when C' cannot
fill every role (Algorithm 5.2 counts each of a member's resources, a member holds one role).
Members left without a role are released. At a re-plan (:func:`replan`) the cost also has
OUTSIDE for every vehicle that would change role, and a member whose phase is done keeps
its role, so the fewest roles change.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from bridge.schemas.team import Role, RoleAssignment
from mission.coalition.capabilities import HOVER_FRACTION, UNITS, Body, Capability
from mission.coalition.model import CoalitionInputError, InfeasibleTask, Problem
from mission.coalition.solution import Solution, heuristic, optimum

KINDS = ("lift", "relay", "mule", "sensor")
NEED_KEYS = {"lift": ("margin_kg",), "relay": ("count", "range_m"), "mule": ("range_m",),
             "sensor": ("range_m", "speed_m_s")}
DEFAULT_MARGIN_KG = 0.01
"""Cable and hook of a lift, kg, added to the load's mass (assumed: the cable of Sec. 2.1 is
massless, a hook and its release are not)."""
DEFAULT_MULE_RANGE_M = math.hypot(0.5, 1.0)
"""What a data mule's radio must reach, m: the base station from its delivery point, 0.5 m
beside the base and 1.0 m above it (``mission.datamule.datamule_mission``'s
``base_standoff_m`` and ``deliver_height_m`` defaults), where it hands the data over RF
once the base is its connected neighbour (C_ij of (3.22)). Its search for the rover uses
the RSS of the rover's own radio, which (3.22) does not gate (docs/datamule.md), so the
search adds no need of the mule's range."""
OUTSIDE = 1e6  # a vehicle outside C' (or changing role): dominates any margin of the cost
FORBIDDEN = 1e12  # a vehicle short of a role's need
TIE = 1e-9  # between vehicles that cover a role equally, a member of C
NODE_LIMIT = 20_000  # MILP branch-and-bound nodes per stage (a node limit, never a time limit)


@dataclass(frozen=True)
class Need:
    """What one role needs of one resource: ``amount`` (unit of the resource) and why."""

    amount: float
    why: str


@dataclass(frozen=True)
class RoleSpec:
    """One role of the task: its name, kind, needs by resource and the parameters it is given."""

    name: str
    kind: str
    needs: dict[str, Need]
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Task:
    """The task as roles, in the order they are assigned and published."""

    name: str
    roles: tuple[RoleSpec, ...]


def _number(where: str, value, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CoalitionInputError(f"{where}: expected a finite number, got {value!r}")
    if positive and not value > 0:
        raise CoalitionInputError(f"{where}: expected a number > 0, got {value!r}")
    return float(value)


def task_from_table(name: str, table: Mapping, bodies: Mapping[str, Body],
                    vectors: Mapping[str, Mapping[str, Capability]]) -> Task:
    """The roles of the planner's ``roles`` table (kind -> needs and parameters, module docstring).

    The lift role's mass comes from the rovers that could hold the sensor role; without a
    sensor role, from every rover of the fleet.
    """
    unknown = sorted(set(table) - set(KINDS))
    if unknown:
        raise CoalitionInputError(f"roles.{unknown[0]}: not a role kind (one of {', '.join(KINDS)})")
    if not table:
        raise CoalitionInputError("roles: the task needs at least one role")
    for kind, spec in table.items():
        if not isinstance(spec, Mapping):
            raise CoalitionInputError(f"roles.{kind}: expected a table, got {spec!r}")
    flight = Need(1.0 / HOVER_FRACTION, f"hovers at <= {HOVER_FRACTION:.0%} of its thrust")
    roles: list[RoleSpec] = []
    if "sensor" in table:
        s = table["sensor"]
        for key in NEED_KEYS["sensor"]:
            if key not in s:
                raise CoalitionInputError(f"roles.sensor.{key}: missing")
        needs = {"ground": Need(_number("roles.sensor.speed_m_s", s["speed_m_s"]), "roles.sensor.speed_m_s"),
                 "sensing": Need(_number("roles.sensor.range_m", s["range_m"]), "roles.sensor.range_m")}
        if "mule" in table:  # the mule uploads the sensor's data over an optical link: both ends need one
            needs["optical"] = Need(1.0, "an optical transceiver (the mule's upload)")
        sensor = RoleSpec("sensor", "sensor", needs, {k: v for k, v in s.items() if k not in NEED_KEYS["sensor"]})
    if "lift" in table:
        spec = table["lift"]
        margin = _number("roles.lift.margin_kg", spec.get("margin_kg", DEFAULT_MARGIN_KG), positive=False)
        rovers = [b for b in bodies.values() if b.kind == "rover"]
        if "sensor" in table:
            rovers = [b for b in rovers if can_hold(vectors.get(b.name, {}), sensor)] or rovers
        if not rovers:
            raise CoalitionInputError("roles.lift: the fleet has no rover to lift (its mass sizes the lift role)")
        heaviest = max(rovers, key=lambda b: (b.mass.amount, b.name))
        roles.append(RoleSpec("lifter", "lift", {
            "flight": flight,
            "lift": Need(heaviest.mass.amount + margin,
                         f"{heaviest.name}'s mass {heaviest.mass.amount:g} kg ({heaviest.mass.source}) "
                         f"+ margin {margin:g} kg")},
            {k: v for k, v in spec.items() if k not in NEED_KEYS["lift"]}))
    if "relay" in table:
        spec = table["relay"]
        for key in NEED_KEYS["relay"]:
            if key not in spec:
                raise CoalitionInputError(f"roles.relay.{key}: missing")
        count = spec["count"]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise CoalitionInputError(f"roles.relay.count: expected an integer >= 1, got {count!r}")
        radio = Need(_number("roles.relay.range_m", spec["range_m"]), "roles.relay.range_m")
        rest = {k: v for k, v in spec.items() if k not in NEED_KEYS["relay"]}
        roles += [RoleSpec(f"relay-{k}", "relay", {"flight": flight, "radio": radio}, {"index": k, **rest})
                  for k in range(1, count + 1)]
    if "mule" in table:
        spec = table["mule"]
        reach = (Need(_number("roles.mule.range_m", spec["range_m"]), "roles.mule.range_m") if "range_m" in spec
                 else Need(DEFAULT_MULE_RANGE_M, "the base from its delivery point 0.5 m beside and 1.0 m above it"))
        roles.append(RoleSpec("mule", "mule", {"flight": flight, "optical": Need(1.0, "an optical transceiver"),
                                               "radio": reach},
                              {k: v for k, v in spec.items() if k not in NEED_KEYS["mule"]}))
    if "sensor" in table:
        roles.append(sensor)
    return Task(name, tuple(roles))


def can_hold(vector: Mapping[str, Capability], role: RoleSpec) -> bool:
    """Whether a vehicle with ``vector`` meets every need of ``role``."""
    return all(vector[r].amount >= n.amount if r in vector else False for r, n in role.needs.items())


def coverage(vector: Mapping[str, Capability], role: RoleSpec) -> float:
    """sum_j a_ij / n_j over the role's resources: how far the vehicle covers the role."""
    return sum(vector[r].amount / n.amount for r, n in role.needs.items() if r in vector)


def one_role_needs(task: Task) -> dict[str, tuple[float, ...]]:
    """The amounts one role needs of each resource, by resource (sorted), each ascending."""
    needs: dict[str, set[float]] = {}
    for role in task.roles:
        for r, n in role.needs.items():
            needs.setdefault(r, set()).add(n.amount)
    return {r: tuple(sorted(needs[r])) for r in sorted(needs)}


def one_role_worth(amount: float | None, needs: tuple[float, ...]) -> float:
    """W(i, j): the largest of one role's ``needs`` of a resource that ``amount`` meets, else 0."""
    return max((n for n in needs if amount is not None and amount >= n), default=0.0)


def problem(task: Task, vectors: Mapping[str, Mapping[str, Capability]], fleet) -> Problem:
    """w^tau (5.6) and W^A (5.8) of ``fleet`` (names, in this order) for ``task`` (module docstring)."""
    needs = one_role_needs(task)
    requires = {r: sum(role.needs[r].amount for role in task.roles if r in role.needs) for r in needs}
    rows = [[one_role_worth(getattr(vectors[a].get(r), "amount", None), amounts) for r, amounts in needs.items()]
            for a in fleet]
    if not rows:
        raise CoalitionInputError("no vehicle left in the fleet")
    return Problem(list(requires.values()), rows, agents=tuple(fleet), resources=tuple(requires))


@dataclass(frozen=True)
class Team:
    """A revision of the plan: the coalition, the optimum beside it, and the roles.

    ``assignment`` is what the planner publishes; ``heuristic`` and ``optimum`` are None when
    no coalition exists (``assignment.feasible`` False, its ``reason`` says why).
    """

    assignment: RoleAssignment
    problem: Problem | None
    heuristic: Solution | None
    optimum: Solution | None
    proven: bool
    coalition: tuple[str, ...]
    released: tuple[str, ...]
    added: tuple[str, ...]


def _holder_params(role: RoleSpec, holders: Mapping[str, str], bodies: Mapping[str, Body]) -> dict:
    params = dict(role.params)
    if role.kind == "lift" and "sensor" in holders:
        load = bodies[holders["sensor"]]
        params |= {"pickup": load.name, "load_mass_kg": load.mass.amount}
    return params


def _unfillable(task: Task, vectors, left) -> list[str]:
    lines = []
    for role in task.roles:
        if not any(can_hold(vectors[v], role) for v in left):
            short = ", ".join(f"{r} >= {n.amount:.4g} {UNITS[r]} ({n.why})" for r, n in role.needs.items())
            best = {r: max(((vectors[v][r].amount, v) for v in left if r in vectors[v]), default=None)
                    for r in role.needs}
            have = ", ".join(f"best {r} {b[0]:.4g} ({b[1]})" if b else f"no {r}" for r, b in best.items())
            lines.append(f"no vehicle left can hold {role.name} (needs {short}; {have})")
    return lines


def assign(task: Task, vectors: Mapping[str, Mapping[str, Capability]], left, members, preferred,
           held: Mapping[str, str] | None = None, fixed: frozenset = frozenset()) -> dict[str, str] | None:
    """Role name -> vehicle, one vehicle per role, from ``left`` (module docstring's cost);
    ``members`` is C, ``preferred`` C', ``held`` the current role of each vehicle (re-plan),
    ``fixed`` the vehicles that must keep theirs. None when no assignment fills every role."""
    left = list(left)
    if len(left) < len(task.roles):
        return None
    held = dict(held or {})
    cost = np.zeros((len(task.roles), len(left)))
    for i, role in enumerate(task.roles):
        for k, v in enumerate(left):
            if not can_hold(vectors[v], role) or (v in fixed and held.get(v) != role.name):
                cost[i, k] = FORBIDDEN
                continue
            cost[i, k] = -coverage(vectors[v], role) + OUTSIDE * (v not in preferred) + TIE * (v not in members)
            if held and held.get(v) != role.name:
                cost[i, k] += OUTSIDE
    rows, cols = linear_sum_assignment(cost)
    if len(rows) < len(task.roles) or any(cost[r, c] >= FORBIDDEN for r, c in zip(rows, cols)):
        return None
    return {task.roles[r].name: left[c] for r, c in zip(rows, cols)}


def _team(task: Task, vectors, bodies, fleet, lost: Mapping[str, str], revision: int, t_s: float,
          reason: str, method: str, held: Mapping[str, str] | None, done: frozenset) -> Team:
    left = [v for v in fleet if v not in lost]
    fleet_names = tuple(fleet)

    def infeasible(why: str) -> Team:
        return Team(RoleAssignment(revision, t_s, task.name, fleet_names, dict(lost), (), False,
                                   f"{reason}; {why}"), None, None, None, False, (), (), ())

    try:
        p = problem(task, vectors, left)
    except CoalitionInputError as exc:
        return infeasible(str(exc))
    if p.uncovered():
        return infeasible("; ".join([InfeasibleTask(p).message] + _unfillable(task, vectors, left)))
    h = heuristic(p)
    o, proven = optimum(p, time_limit_s=None, node_limit=NODE_LIMIT)
    chosen = h if method == "heuristic" else o
    rows = {a: tuple(p.capabilities[i]) for i, a in enumerate(p.agents)}
    coalition = chosen.names
    preferred = set(coalition) | {a for a in left if rows[a] in {rows[m] for m in coalition}}
    if held:  # a re-plan: the vehicles holding a role now are the team to keep
        preferred |= set(held)
    fixed = frozenset(v for v in done if v in left)
    holders = assign(task, vectors, left, set(coalition), preferred, held, fixed)
    if holders is None:
        lines = _unfillable(task, vectors, left) or [
            "the roles cannot go to distinct vehicles left" + (" with the finished phases' members kept" if fixed else "")]
        return infeasible("; ".join(lines))
    by_kind = {r.kind: holders[r.name] for r in task.roles}
    roles = tuple(Role(r.name, r.kind, holders[r.name], _holder_params(r, by_kind, bodies)) for r in task.roles)
    members = tuple(holders[r.name] for r in task.roles)
    assignment = RoleAssignment(revision, t_s, task.name, fleet_names, dict(lost), members, True, reason, roles)
    return Team(assignment, p, h, o, proven, coalition, tuple(m for m in coalition if m not in members),
                tuple(m for m in members if m not in coalition))


def form_team(task: Task, vectors, bodies, fleet, method: str = "heuristic", t_s: float = 0.0) -> Team:
    """Revision 0: the coalition of ``fleet`` (vehicle names, by name) and its roles."""
    return _team(task, vectors, bodies, fleet, {}, 0, t_s, "initial plan", method, None, frozenset())


def replan(task: Task, vectors, bodies, previous: RoleAssignment, lost: Mapping[str, str], t_s: float,
           reason: str, method: str = "heuristic", done: frozenset = frozenset()) -> Team:
    """The next revision after ``lost`` (vehicle -> why): the team kept, the lost roles refilled
    from the vehicles left (``done``: members whose phase is done keep their role)."""
    held = {r.vehicle: r.name for r in previous.roles if r.vehicle not in lost}
    return _team(task, vectors, bodies, previous.fleet, lost, previous.revision + 1, t_s, reason, method,
                 held, done)
