"""What the application on top of the bus tells the bus floor, which names nothing above it.

The bus floor starts runs of its own, a trial of a sweep (:mod:`bridge.trials`) and a
timed benchmark run (:mod:`bridge.bench_run`), as subprocesses of the application's
command; and it finds a bundled scenario by name in the application's scenario packages
(:func:`bridge.scenario.bundled_scenarios`). The application (the ``skyground`` package)
sets both with :func:`install` when it is imported.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType


class NoApplication(RuntimeError):
    """The bus floor was asked for the application's command before one was installed."""


@dataclass(frozen=True)
class Application:
    """The application's command and scenario packages.

    Attributes
    ----------
    command : tuple of str
        The argv that runs the application's command line, before its subcommand
        (``(sys.executable, "-m", "skyground")``).
    scenario_packages : tuple of module
        Packages whose ``*.toml`` files are the bundled scenarios, searched in this order.
    """

    command: tuple[str, ...]
    scenario_packages: tuple[ModuleType, ...]


_installed: Application | None = None


def install(application: Application) -> None:
    """Make ``application`` the one the bus floor asks."""
    global _installed
    _installed = application


def command() -> list[str]:
    """The application's command line, to which a subcommand and its options are added.

    Raises
    ------
    NoApplication
        If no application was installed (the bus floor alone has no command line).
    """
    if _installed is None:
        raise NoApplication("no application installed (bridge.application.install): no command to run")
    return list(_installed.command)


def scenario_packages() -> tuple[ModuleType, ...]:
    """The packages of the bundled scenarios; none before an application is installed."""
    return () if _installed is None else _installed.scenario_packages
