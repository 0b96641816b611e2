"""Which MAVLink system id each vehicle of a run has, from the run's scenario.

A vehicle participant (``vehicles.quadrotor_participant``, ``vehicles.rover_participant``)
names its bodies ``<name>`` or ``<name>-<i>`` and numbers them from its ``system_id`` up
(:func:`vehicles.batch.read_batch`); a mission participant that commands one of them needs
that number. A role is given at run time as a body name, so a role-taking participant looks
the number up here, in the scenario as it runs: the run folder's ``scenario.toml``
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


def system_ids(scenario: Scenario) -> dict[str, int]:
    """Body name -> MAVLink system id of every MAVLink vehicle of ``scenario``."""
    out: dict[str, int] = {}
    for spec in scenario.participants:
        cls = params_class(load_participant_module(spec.module, spec.module_dir))
        if not (isinstance(cls, type) and issubclass(cls, VehicleParams)):
            continue
        p = parse_params(cls, spec.params)
        out.update(zip(body_names(spec.name, p.count), range(p.system_id, p.system_id + p.count), strict=True))
    return out


def run_system_ids(out_dir: Path) -> dict[str, int]:
    """:func:`system_ids` of the run writing into ``out_dir`` (its ``scenario.toml``)."""
    return system_ids(load(str(Path(out_dir) / SCENARIO_FILE)))
