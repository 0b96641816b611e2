"""The pytest plugin of skyground: lockstep integration tests of a user's own code.

Installed with skyground (entry point ``pytest11``: ``skyground = "skyground.pytest_plugin"``),
it gives every test the fixture :func:`skyground_sim`, a factory of
:class:`skyground.api.Simulation` runs written into the test's ``tmp_path`` and closed at
teardown (whatever the test did), so no run is left open and, on the multi-process bus
(``in_process=False``), no process is left running::

    @pytest.mark.parametrize("in_process", [True, False])
    def test_lift_climbs(skyground_sim, in_process):
        sim = skyground_sim("lift", seed=0, in_process=in_process)
        quad = sim.mavlink("quad1")
        sim.run_until(5.0)
        assert sim.state("quad1").position[2] > 0.3
        assert quad.armed

The plugin imports skyground's API only when a test asks for the fixture, so pytest starts
as fast with it as without it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from skyground.api import Simulation


@pytest.fixture
def skyground_sim(tmp_path: Path) -> Iterator[Callable[..., Simulation]]:
    """A factory ``skyground_sim(scenario, **options)`` of open simulations.

    It takes the arguments of :func:`skyground.open` (``in_process=False``: the
    multi-process bus); without ``out`` each run goes to its own folder
    ``tmp_path / "<scenario>-<i>"``. Every simulation it made is closed at teardown
    (``summary.json`` written, nothing left open or running).
    """
    from skyground.api import open as open_simulation

    opened: list[Simulation] = []

    def factory(scenario: str | Path, **options: Any) -> Simulation:
        options.setdefault("out", tmp_path / f"{Path(str(scenario)).stem}-{len(opened)}")
        sim = open_simulation(scenario, **options)
        opened.append(sim)
        return sim

    yield factory
    for sim in opened:
        sim.close()
