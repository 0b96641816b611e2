"""A quadrotor participant's ``load`` table: the cable-suspended load it starts with, and
the checks that need the vehicle too (where the load rests, whether the vehicle can hover
with it), made before step 0 under the names the scenario wrote.

The load may be a ground rover of the scenario (``body = "rovers-0"``): its mass and
radius then come from the rover's model (``params/octoroach.toml``: m_l = mass_kg, the
centre rests half the platform's height above the ground), and the rover participant
marked ``carried_by`` this quadrotor takes its pose from the load's state while carried.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bridge.params import ParamError, param
from vehicles.params import (
    MAX_MASS_KG, LoadParams, QuadrotorParams, check_position, load_load_params, load_rover_params,
)

MAX_CABLE_M = 100.0  # the cable is massless (Sec. 2.1): a longer real cable would outweigh its load
MAX_RADIUS_M = 10.0


@dataclasses.dataclass(frozen=True)
class LoadTable:
    """The cable-suspended load of Sec. 2.1-2.3 (Experiment 1 values: Sec. 2.6.2-2.6.3)."""

    position: tuple[float, float, float] = param(unit="m", doc="start of the load centre, ENU", symbol="r_l0")
    body: str | None = param(None, ref="body", doc="the rover this load is (mass and radius from its "
                             "model; that rover participant says carried_by this vehicle)")
    mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG, symbol="m_l",
                                  doc="load mass (default: the body's model, else params/load_experiment1.toml)")
    cable_length_m: float | None = param(None, unit="m", gt=0, le=MAX_CABLE_M, symbol="l", doc="cable length")
    radius_m: float | None = param(None, unit="m", ge=0, le=MAX_RADIUS_M, doc="ball radius: the centre rests this high")
    elasticity: float | None = param(None, ge=0, le=1, symbol="k_e (2.13)", doc="cable-collision restitution")
    tension_epsilon_n: float | None = param(None, unit="N", gt=0, le=1e3, symbol="epsilon (2.17)",
                                            doc="Pull -> Raise guard")

    def load_params(self) -> LoadParams:
        """The load's parameters: the values given here over the body's model (a rover:
        its mass, half its height as the radius) or over the experiment's load."""
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                 if f.name not in ("position", "body") and getattr(self, f.name) is not None}
        base = load_load_params()
        if self.body is not None:
            rover = load_rover_params()
            base = dataclasses.replace(base, mass_kg=rover.mass_kg, radius_m=0.5 * rover.height_m)
        return dataclasses.replace(base, **given)

    def check(self, physics: QuadrotorParams, first_position) -> None:
        """Refuse a load the vehicle starting at ``first_position`` (m, ENU) cannot start with.

        Raises
        ------
        ParamError
            ``load.position``: below its resting height (ground + radius), outside the
            workspace, or farther from the vehicle than the cable is long.
        """
        load = self.load_params()
        rest = physics.ground_height_m + load.radius_m
        check_position("load.position", self.position, physics.ground_height_m)
        if self.position[2] < rest - 1e-9:
            raise ParamError("load.position", f"z = {self.position[2]:g} m is below where the load's centre "
                             f"rests (ground {physics.ground_height_m:g} m + radius_m {load.radius_m:g} m)")
        apart = float(np.linalg.norm(np.subtract(first_position, self.position)))
        if apart > load.cable_length_m + 1e-9:
            what = "cable_length_m" if self.cable_length_m is not None else "the cable length"
            raise ParamError("load.position", f"{apart:g} m from the vehicle, farther than {what} "
                             f"({load.cable_length_m:g} m): the cable does not stretch")


def check_hover(packaged: QuadrotorParams, physics: dict, load: LoadTable | None,
                hover_range: tuple[float, float]) -> None:
    """Refuse a vehicle whose hover thrust, (m_q + m_l) g / 4 f_max, falls outside
    MPC_THR_HOVER's ``hover_range``.

    The error names the field the scenario wrote whose packaged value would make the
    vehicle hover in range (e.g. ``physics.max_thrust_n``), else the first one it wrote.
    """
    default_load = 0.0 if load is None else dataclasses.replace(load, mass_kg=None).load_params().mass_kg
    base = {"physics.mass_kg": packaged.mass_kg, "load.mass_kg": default_load,
            "physics.max_thrust_n": packaged.max_thrust_n, "physics.gravity_m_s2": packaged.gravity_m_s2}
    written = {f"physics.{key}": float(physics[key]) for key in ("mass_kg", "max_thrust_n", "gravity_m_s2")
               if key in physics}
    if load is not None and load.mass_kg is not None:
        written["load.mass_kg"] = load.mass_kg
    low, high = hover_range

    def fraction(values: dict) -> float:
        return ((values["physics.mass_kg"] + values["load.mass_kg"]) * values["physics.gravity_m_s2"]
                / (4.0 * values["physics.max_thrust_n"]))

    actual = {**base, **written}
    if low <= fraction(actual) <= high:
        return
    field = next((name for name in written if low <= fraction({**actual, name: base[name]}) <= high),
                 next(iter(written), "load"))
    raise ParamError(field, f"the vehicle would hover at {100 * fraction(actual):.3g} % of its thrust "
                     f"(({actual['physics.mass_kg']:g} + {actual['load.mass_kg']:g} kg) g / 4 f_max); "
                     f"it must be {100 * low:g}-{100 * high:g} % (MPC_THR_HOVER)")
