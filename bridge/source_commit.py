"""The git commit skyground's code comes from (``summary.json`` ``software.git_commit``).

Run from a checkout (or an editable install of one), it is the checkout's ``HEAD``; installed
with ``pip install .`` from a checkout, it is the ``HEAD`` the package was built from, which
the build hook (:mod:`bridge.build_hook`) writes into the installed package as
:data:`BUILD_FILE`. ``+dirty`` marks local edits to tracked files; None: neither (a wheel or
sdist built outside a checkout, or no ``git``). Only the standard library: the build hook
loads this module before any dependency is installed.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

BUILD_FILE = "build_commit.json"  # beside this module in an installed package
_GIT_TIMEOUT_S = 5.0


def checkout_commit(root: Path) -> str | None:
    """``HEAD`` of the git checkout at ``root``, ``+dirty`` with local edits, or None."""
    if not (root / ".git").exists():  # a folder, or a file in a worktree
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=_GIT_TIMEOUT_S, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=_GIT_TIMEOUT_S, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "") if head else None


def built_commit(package_dir: Path) -> str | None:
    """The commit recorded in ``package_dir``'s :data:`BUILD_FILE` at build time, or None."""
    try:
        recorded = json.loads((package_dir / BUILD_FILE).read_text()).get("git_commit")
    except (OSError, ValueError, AttributeError):
        return None
    return recorded if isinstance(recorded, str) and recorded else None


def source_commit() -> str | None:
    """The commit of the code running now: its checkout's, else the one it was built from."""
    here = Path(__file__).resolve().parent
    return checkout_commit(here.parent) or built_commit(here)
