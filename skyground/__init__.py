"""skyground: the application on top of the bus, the vehicles, the channel and the missions.

It holds the ``skyground`` command (:mod:`skyground.cli`, ``python -m skyground``) and the
Python API (:mod:`skyground.api`: ``skyground.open(scenario)`` gives a
:class:`~skyground.api.Simulation` to step, read and command; loaded on first use, so the
command starts without it), and the pytest plugin (:mod:`skyground.pytest_plugin`); ``skyground.__version__`` is the installed version.
Importing it tells the bus floor the command a trial or a timed benchmark run starts and
where the bundled scenarios are (:mod:`bridge.application`); nothing below imports it.
"""

import sys
from typing import TYPE_CHECKING

import mission.scenarios
from bridge import application
from skyground.version import __version__

if TYPE_CHECKING:
    from skyground.api import RunFailed, Simulation, open

__all__ = ["RunFailed", "Simulation", "__version__", "open"]

application.install(application.Application(command=(sys.executable, "-m", "skyground"),
                                             scenario_packages=(mission.scenarios,)))


def __getattr__(name: str):
    """``skyground.open``, ``Simulation`` and ``RunFailed`` from :mod:`skyground.api`, imported on first use."""
    if name in ("RunFailed", "Simulation", "open"):
        from skyground import api

        return getattr(api, name)
    raise AttributeError(f"module 'skyground' has no attribute {name!r}")
