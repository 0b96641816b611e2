"""The lift closed loop in this process: the bundled ``lift`` scenario on the in-process bus.

The vehicle is the real ``vehicles.quadrotor_participant`` and the mission the real
``mission.lift.participant``, stepped by :class:`bridge.local_bus.LocalBus` with the bus's
delivery rule (what either side publishes at step k reaches the other at step k+1). Used
by the tests (fast tuning, the mission's internals at hand) and by :mod:`mission.lift.bench`
as the in-process baseline.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import mission.scenarios
from bridge.local_bus import LocalBus
from bridge.scenario import apply_overrides, load
from mission.lift.client import LiftClient
from mission.lift.record import LiftRecord

SCENARIO = str(Path(mission.scenarios.__file__).with_name("lift.toml"))  # the bundled file: no application needed
VEHICLE, MISSION = "quad1", "lift"


@dataclass(frozen=True)
class HarnessSetup:
    """The Experiment-1 rig of Sec. 2.6.2-2.6.3 (the bundled ``lift`` scenario's values).

    Attributes
    ----------
    quad_position : tuple of float
        Start of the quadrotor on the ground, m, ENU.
    load_position : tuple of float
        Start of the load centre, m, ENU (r_l0).
    load_mass_kg, cable_length_m : float
        True load mass and cable length (the vehicle's; the mission may not know them).
    duration_s : float
        Simulated time, s.
    step_s : float
        Bus step, s.
    """

    quad_position: tuple[float, float, float] = (-0.5, 0.5, 0.0)
    load_position: tuple[float, float, float] = (0.0, 0.0, 0.038)
    load_mass_kg: float = 0.178
    cable_length_m: float = 1.0
    duration_s: float = 20.0
    step_s: float = 0.01

    def overrides(self, experiment: str) -> list[str]:
        """The ``--set`` assignments that put this rig and ``experiment`` in the scenario."""
        return [
            f"duration_s={self.duration_s!r}", f"step_s={self.step_s!r}",
            f"{VEHICLE}.position={list(self.quad_position)!r}",
            f"{VEHICLE}.load.position={list(self.load_position)!r}",
            f"{VEHICLE}.load.mass_kg={self.load_mass_kg!r}",
            f"{VEHICLE}.load.cable_length_m={self.cable_length_m!r}",
            f"{VEHICLE}.timeseries=false",
            f'{MISSION}.experiment="{experiment}"', f"{MISSION}.plots=false",
        ]


def run_closed_loop(experiment: str, setup: HarnessSetup = HarnessSetup()) -> tuple[list[LiftRecord], LiftClient]:
    """Fly ``experiment`` (a name in lift.toml) in process; the mission's log rows and client."""
    scenario = apply_overrides(load(SCENARIO), setup.overrides(experiment))
    with tempfile.TemporaryDirectory() as tmp:
        bus = LocalBus(scenario, Path(tmp))
        outcome = bus.run()
    if outcome.error:
        raise RuntimeError(f"in-process lift failed: {outcome.error}")
    mission = next(m.participant for m in bus.mounted if m.name == MISSION)
    return mission.rows, mission.client
