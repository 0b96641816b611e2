"""setuptools ``build_py`` hook: record the checkout's git commit in the built package.

``pyproject.toml`` names :class:`BuildPy` as its ``build_py`` command, so ``pip install .``
from a checkout writes ``bridge/build_commit.json`` (:mod:`bridge.source_commit`) into the
package it installs, and the runs of that install report the commit in ``summary.json``.
Only the built copy gets the file; the checkout stays clean. Built outside a checkout (an
sdist), the file records null.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from setuptools.command.build_py import build_py


def _source_commit_module():
    """:mod:`bridge.source_commit`, loaded from its file: at build time ``bridge`` is not
    importable (the build runs outside the project's ``sys.path``)."""
    path = Path(__file__).with_name("source_commit.py")
    spec = importlib.util.spec_from_file_location("_skyground_source_commit", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildPy(build_py):
    """``build_py`` that also writes ``bridge/build_commit.json`` into the build folder."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:  # an editable install runs from the checkout, which knows its commit
            return
        source_commit = _source_commit_module()
        root = Path(self.distribution.src_root or Path.cwd()).resolve()
        target = Path(self.build_lib) / "bridge" / source_commit.BUILD_FILE
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps({"git_commit": source_commit.checkout_commit(root)}) + "\n")
