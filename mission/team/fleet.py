"""What a mission commanding a vehicle must know of it, from the run's scenario.

A vehicle participant (``vehicles.quadrotor_participant``, ``vehicles.rover_participant``)
names its bodies ``<name>`` or ``<name>-<i>`` and numbers them from its ``system_id`` up
(:func:`vehicles.batch.read_batch`); a mission that commands one of them needs that number
and, for a quadrotor, the total thrust its normalised thrust setpoint is scaled by (4 f_max
of its physics, with the participant's ``physics`` overrides: a heavier rotor gives more).
A role is given at run time as a body name, so a role-taking participant looks these
*facts* up here, in the scenario as it runs: the run folder's ``scenario.toml``
(:mod:`bridge.provenance`), written by both buses before any participant starts, with every
``--set`` and ``--seed`` applied. The same file gives the same table on both buses.
"""

from __future__ import annotations

from pathlib import Path

from bridge.modules import load_participant_module
from bridge.params import params_class, parse_params
from bridge.provenance import SCENARIO_FILE
from bridge.scenario import Scenario, load
from vehicles.batch import VehicleParams, body_names

# fact -> what it is (the templates' ``{role.<fact>}``)
FACTS = {"system_id": "MAVLink system id", "max_total_thrust_n": "4 f_max of a quadrotor, N"}


def vehicle_facts(scenario: Scenario) -> dict[str, dict[str, float | int]]:
    """Body name -> its :data:`FACTS` (those it has) for every MAVLink vehicle of ``scenario``."""
    out: dict[str, dict[str, float | int]] = {}
    for spec in scenario.participants:
        cls = params_class(load_participant_module(spec.module, spec.module_dir))
        if not (isinstance(cls, type) and issubclass(cls, VehicleParams)):
            continue
        p = parse_params(cls, spec.params)
        thrust = getattr(p.physics_params(), "max_total_thrust_n", None)
        for i, body in enumerate(body_names(spec.name, p.count)):
            out[body] = {"system_id": p.system_id + i}
            if thrust is not None:
                out[body]["max_total_thrust_n"] = float(thrust)
    return out


def run_vehicle_facts(out_dir: Path) -> dict[str, dict[str, float | int]]:
    """:func:`vehicle_facts` of the run writing into ``out_dir`` (its ``scenario.toml``)."""
    return vehicle_facts(load(str(Path(out_dir) / SCENARIO_FILE)))
