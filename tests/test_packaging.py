"""Packaging and trust: licence, changelog, version, and the git commit an install reports."""

import re
import tomllib
from pathlib import Path

import pytest

from skyground import version

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())


def test_license_is_bsd_3_clause_and_declared_in_pyproject():
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c) 2026, the skyground developers" in text
    assert "Neither the name of the copyright holder nor the names of its" in text  # clause 3
    assert PYPROJECT["project"]["license"] == "BSD-3-Clause"  # an SPDX expression (PEP 639)


def test_changelog_has_an_entry_for_the_version_in_pyproject():
    text = (REPO / "CHANGELOG.md").read_text()
    entries = re.findall(r"^## \[(\d[^\]]*)\] - \d{4}-\d{2}-\d{2}$", text, re.MULTILINE)
    assert entries and entries[0] == PYPROJECT["project"]["version"]
    assert "## [Unreleased]" in text and "### Added" in text


def test_version_comes_from_the_metadata_else_from_the_checkout(monkeypatch, tmp_path):
    import importlib.metadata

    assert version.__version__ == importlib.metadata.version("skyground") == PYPROJECT["project"]["version"]

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    assert version.installed_version() == PYPROJECT["project"]["version"]  # a source checkout
    assert version.checkout_version(tmp_path / "pyproject.toml") == version.UNKNOWN
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    assert version.checkout_version(tmp_path / "pyproject.toml") == version.UNKNOWN
