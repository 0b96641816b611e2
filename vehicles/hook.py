"""An empty cargo hook: the quadrotor catches a body of the scenario at run time.

A quadrotor participant given ``hook = { cable_length_m = 1.0, carryable = ["rover1"] }``
instead of a ``load`` flies with its cable and nothing on it: its load row is Detached
(vehicles.load). MAV_CMD_DO_GRIPPER GRAB (vehicles.mav.gripper) asks :func:`within_reach`
which carryable body the cable's end can catch; the participant then attaches that body
as the load (:func:`vehicles.load.attach`): Setup, slack cable, so the hybrid automaton
of Sec. 2.2-2.3 lifts it as any load (Pull, Raise).

The capture region (docs/vehicles.md "Hooking a body at run time"): the body rests (on
the ground, slower than :data:`REST_SPEED_M_S`), its attachment point -- the point load's
centre, half the body's height above its origin -- lies

* at most ``reach_m`` (0.1 m) aside from the quadrotor, horizontally: the cable hangs
  plumb below the hook and its end catches the body's handle only so close to it, and
* below the quadrotor (which is above the body's top) and no farther than the cable's
  length from it: the cable reaches it, and the load starts with the cable slack (the set Init of Sec. 2.3: the point
  model's cable ends at the load's centre).

The body's position is its ``state/<body>`` as published at the end of the previous bus
step, which holds for the time this step starts at: the same instant as the quadrotor's
own state the grab is judged with (lockstep contract).

One hook holds a body at a time: ``taken`` are the bodies another vehicle's hook holds,
which no grab catches ("rover1 on a hook"). The quadrotor participant counts its own
vehicles' hooks as of the grab (a grab earlier in the same step included, so two of them
never catch one body in one step) and another participant's from its ``hook/<quad>``
report of the previous step (bridge.schemas.hook). That report is one step old: two
vehicles of *different* participants granted a grab of one body in the very same step
would both catch it. Both hooks then lie within ``reach_m`` of the same point, their
vehicles' centres within 0.2 m of each other, a collision of the two airframes before it
is a question of the hook; it is not arbitrated.

The carryable bodies are ground rovers of the packaged model: the load's mass and radius
are the rover's (``params/octoroach.toml``: 35 g, half its 3 cm height), unless the table
gives ``mass_kg`` / ``radius_m``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from bridge.params import ParamError, param
from bridge.schemas.state import BodyState
from vehicles.load_table import MAX_CABLE_M, MAX_RADIUS_M, LoadTable
from vehicles.params import MAX_MASS_KG, LoadParams, load_load_params, load_rover_params

REACH_M = 0.1
"""Default horizontal capture radius of the hook, m."""
REST_SPEED_M_S = 0.01
"""A body moving faster than this is not caught (it is not at rest), m/s."""


@dataclasses.dataclass(frozen=True)
class HookTable:
    """An empty cargo hook on every vehicle of the participant (see the module docstring)."""

    carryable: tuple[str, ...] = param(ref="body", doc="the bodies (rovers) the hook may catch")
    cable_length_m: float | None = param(None, unit="m", gt=0, le=MAX_CABLE_M, symbol="l",
                                         doc="cable length (default: params/load_experiment1.toml's)")
    reach_m: float = param(REACH_M, unit="m", gt=0, le=1.0, doc="horizontal capture radius around the "
                           "point below the quadrotor")
    mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG, symbol="m_l",
                                  doc="mass of a caught body (default: the rover model's)")
    radius_m: float | None = param(None, unit="m", ge=0, le=MAX_RADIUS_M,
                                   doc="height of the attachment point above a caught body's origin "
                                   "(default: half the rover model's height)")

    def __post_init__(self) -> None:
        if not self.carryable:
            raise ParamError("hook.carryable", "name at least one body the hook may catch")
        if len(set(self.carryable)) != len(self.carryable):
            raise ParamError("hook.carryable", f"names a body twice: {list(self.carryable)}")

    def load_params(self) -> LoadParams:
        """The load a caught body becomes: the rover model's mass and half its height, the
        cable given here, the rest of the experiment's load."""
        rover = load_rover_params()
        given = {name: value for name, value in (("cable_length_m", self.cable_length_m),
                                                   ("mass_kg", self.mass_kg), ("radius_m", self.radius_m))
                 if value is not None}
        return dataclasses.replace(load_load_params(), mass_kg=rover.mass_kg, radius_m=0.5 * rover.height_m,
                                   **given)

    def heaviest(self) -> LoadTable:
        """The caught load as a ``load`` table, for the hover check (vehicles.load_table)."""
        return LoadTable(position=(0.0, 0.0, 0.0), body=self.carryable[0], mass_kg=self.mass_kg)


def within_reach(hook: HookTable, load: LoadParams, quad_m: np.ndarray, bodies: Mapping[str, BodyState | None],
                 taken: set[str]) -> tuple[str | None, str]:
    """The first carryable body the hook at ``quad_m`` (m, ENU, (3,)) catches, and why.

    Returns
    -------
    tuple
        (body, "") for a catch; (None, reason) otherwise: the nearest body and what keeps
        it out of the region, short enough for one STATUSTEXT ("rover1 0.3 m aside",
        "rover1 1.48 m away" (beyond the cable), "rover1 not below", "rover1 moving",
        "rover1 unseen" (no state yet), "rover1 on a hook" (another vehicle's)).
    """
    quad_m = np.asarray(quad_m, dtype=float)
    misses = []
    for name in hook.carryable:
        state = bodies.get(name)
        if state is None:
            misses.append((math.inf, f"{name} unseen"))
            continue
        if name in taken:
            misses.append((math.inf, f"{name} on a hook"))
            continue
        point = np.asarray(state.position, dtype=float) + [0.0, 0.0, load.radius_m]
        aside = float(np.linalg.norm(quad_m[:2] - point[:2]))
        below = float(quad_m[2] - point[2])  # the hook over the attachment point
        apart = float(np.linalg.norm(quad_m - point))
        speed = float(np.linalg.norm(state.velocity))
        if not state.on_ground or speed > REST_SPEED_M_S:
            misses.append((aside, f"{name} moving"))
        elif aside > hook.reach_m:
            misses.append((aside, f"{name} {aside:.2g} m aside"))
        elif below <= load.radius_m:
            misses.append((aside, f"{name} not below"))
        elif apart > load.cable_length_m:
            misses.append((aside, f"{name} {apart:.3g} m away"))
        else:
            return name, ""
    misses.sort(key=lambda miss: miss[0])
    return None, misses[0][1]
