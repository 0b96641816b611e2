"""Packaging and trust: licence, changelog, version, and the git commit an install reports."""

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

from bridge import source_commit
import skyground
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

    assert skyground.__version__ == version.__version__ == importlib.metadata.version("skyground")
    assert version.__version__ == PYPROJECT["project"]["version"]

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    # without metadata: the pyproject.toml beside the package where it runs from a checkout;
    # an installed copy (site-packages, as in CI) has none and says so
    beside = Path(version.__file__).resolve().parent.parent / "pyproject.toml"
    assert version.installed_version() == (PYPROJECT["project"]["version"] if beside.is_file() else version.UNKNOWN)
    assert version.checkout_version(REPO / "pyproject.toml") == PYPROJECT["project"]["version"]
    assert version.checkout_version(tmp_path / "pyproject.toml") == version.UNKNOWN
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    assert version.checkout_version(tmp_path / "pyproject.toml") == version.UNKNOWN


def test_the_commit_comes_from_the_checkout_else_from_the_build_file(tmp_path):
    assert source_commit.checkout_commit(tmp_path) is None  # not a checkout
    assert source_commit.built_commit(tmp_path) is None  # no build file
    (tmp_path / source_commit.BUILD_FILE).write_text('{"git_commit": null}\n')
    assert source_commit.built_commit(tmp_path) is None
    (tmp_path / source_commit.BUILD_FILE).write_text('{"git_commit": "abc123+dirty"}\n')
    assert source_commit.built_commit(tmp_path) == "abc123+dirty"
    (tmp_path / source_commit.BUILD_FILE).write_text("not json")
    assert source_commit.built_commit(tmp_path) is None


def _git(cwd: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True, check=True,
                          timeout=60).stdout.strip()


def _fresh_clone(tmp_path: Path) -> Path:
    """The worktree's files (tracked and new, as they are now) committed into a new repository."""
    clone = tmp_path / "clone"
    listed = _git(REPO, "ls-files", "--cached", "--others", "--exclude-standard", "-z").split("\0")
    for name in filter(None, listed):
        if (REPO / name).is_file():
            (clone / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, clone / name)
    _git(clone.parent, "init", "--quiet", str(clone))
    _git(clone, "add", "-A")
    _git(clone, "-c", "user.name=t", "-c", "user.email=t@example.org", "commit", "--quiet", "-m", "clone")
    return clone


@pytest.mark.slow
def test_pip_install_from_a_checkout_records_its_head_in_summary_json(tmp_path):
    """The README's `pip install .` (build isolation, a real setuptools build) into a new venv;
    the dependencies come from this interpreter's site-packages through a .pth file."""
    clone = _fresh_clone(tmp_path)
    head = _git(clone, "rev-parse", "HEAD")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # only the install is imported
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")  # pip, numpy, zenoh, ...
    install = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "."], cwd=clone,
                             capture_output=True, text=True, timeout=600, env=env)
    assert install.returncode == 0, install.stderr
    assert json.loads((site / "bridge" / source_commit.BUILD_FILE).read_text()) == {"git_commit": head}
    assert _git(clone, "status", "--porcelain", "--untracked-files=no") == ""  # the build left the checkout clean
    metadata = next(site.glob("skyground-*.dist-info"))
    assert "License-Expression: BSD-3-Clause" in (metadata / "METADATA").read_text()
    assert list(metadata.rglob("LICENSE"))
    out = tmp_path / "run"
    run = subprocess.run([str(venv / "bin" / "skyground"), "run", "pingpong", "--in-process", "--duration", "0.2",
                          "--out", str(out), "--no-progress"], cwd=clone, capture_output=True, text=True,
                         timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["software"]["git_commit"] == head
    assert summary["software"]["versions"]["skyground"] == PYPROJECT["project"]["version"]
