"""The version of skyground: ``__version__``.

From the installed distribution's metadata (``pyproject.toml`` at build time); in a source
checkout that is not installed, from the checkout's ``pyproject.toml``.
"""

from __future__ import annotations

import importlib.metadata
import tomllib
from pathlib import Path

DISTRIBUTION = "skyground"
UNKNOWN = "0+unknown"  # a PEP 440 local version: neither installed nor in a checkout


def installed_version() -> str:
    """The version of the installed ``skyground`` distribution, else of the checkout."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return checkout_version(Path(__file__).resolve().parent.parent / "pyproject.toml")


def checkout_version(pyproject: Path) -> str:
    """``project.version`` of ``pyproject``, or :data:`UNKNOWN` without a readable one."""
    try:
        return str(tomllib.loads(pyproject.read_text())["project"]["version"])
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        return UNKNOWN


__version__ = installed_version()
