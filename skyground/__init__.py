"""skyground: the application on top of the bus, the vehicles, the channel and the missions.

It holds the ``skyground`` command (:mod:`skyground.cli`, ``python -m skyground``).
Importing it tells the bus floor the command a trial or a timed benchmark run starts and
where the bundled scenarios are (:mod:`bridge.application`); nothing below imports it.
"""

import sys

import mission.scenarios
from bridge import application

application.install(application.Application(command=(sys.executable, "-m", "skyground"),
                                             scenario_packages=(mission.scenarios,)))
