"""`--against COMMIT`: the reference is that commit's own tree, run from its own code,
alternated with this checkout's, and removed afterwards whatever ends the comparison."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import skyground  # noqa: F401  (installs the application whose command the current side runs)
from bridge.bench_against import (BadReference, Side, _figure, compare, current_side, pick,
                                  reference_side, supported_options)
from conftest import run_cli

pytestmark = pytest.mark.bench


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


@pytest.fixture
def repo(tmp_path) -> tuple[Path, str, str]:
    """A repository whose package ``bridge`` says which of two commits it is."""
    root = tmp_path / "repo"
    (root / "bridge").mkdir(parents=True)
    _git(tmp_path, "init", "-q", str(root))
    shas = []
    for version in ("old", "new"):
        (root / "bridge" / "__init__.py").write_text(f"VERSION = {version!r}\n")
        _git(root, "add", "-A")
        _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", version)
        shas.append(_git(root, "rev-parse", "HEAD"))
    return root, shas[0], shas[1]


def test_the_reference_imports_its_own_tree_and_is_removed_after(repo):
    root, old, _ = repo
    with reference_side(old[:7], root) as reference:
        folder = reference.root
        side = Side("reference", reference.commit, folder, (sys.executable,))
        out = side.run(["-c", "import bridge; print(bridge.VERSION, bridge.__file__)"], timeout_s=60.0)
        # the old commit's code, not this checkout's bridge nor the installed one
        assert out.stdout.split() == ["old", str(folder / "bridge" / "__init__.py")], out
        assert reference.commit == old[:12]
    assert not folder.exists()


@pytest.mark.parametrize("stop", ["interrupt", "sigterm"])
def test_the_reference_is_removed_on_ctrl_c_and_sigterm(repo, stop):
    root, old, _ = repo
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        with reference_side(old, root) as reference:
            folder = reference.root
            assert (folder / "bridge" / "__init__.py").exists()
            if stop == "sigterm":
                os.kill(os.getpid(), signal.SIGTERM)
            raise KeyboardInterrupt
    assert not folder.exists()
    assert signal.getsignal(signal.SIGTERM) == before  # the previous handler is back


def test_unknown_commit_and_non_repository_are_refused_with_one_line(repo, tmp_path):
    root, _, _ = repo
    with pytest.raises(BadReference, match="'deadbeef' is not a commit of"):
        with reference_side("deadbeef", root):
            pass
    plain = tmp_path / "plain"
    plain.mkdir()
    with pytest.raises(BadReference, match="is not a git repository"):
        with reference_side("HEAD", plain):
            pass
    result = run_cli("bench", "vehicles", "--against", "deadbeef", "--repo", str(root))
    assert result.returncode == 2 and "'deadbeef' is not a commit of" in result.stderr
    assert "Traceback" not in result.stderr


def test_options_the_reference_lacks_are_dropped_and_named():
    kept, dropped = supported_options(current_side(), ["bench", "missions"],
                                      ["--json", "--no-such-flag", "7", "--repeats", "1"])
    assert kept == ["--json", "--repeats", "1"] and dropped == ["--no-such-flag", "7"]


def test_figures_are_medians_per_side_and_ratios_per_pair():
    runs = {"current": [{"a": {"rtf": 2.0}}, {"a": {"rtf": 4.0}}, {"a": {"rtf": 3.0}}],
            "reference": [{"a": {"rtf": 1.0}}, {"a": {"rtf": 1.0}}, {"a": {"rtf": 2.0}}]}
    row = _figure("a.rtf", runs)
    assert row["current_median"] == 3.0 and row["reference_median"] == 1.0 and row["ratio"] == 3.0
    assert row["pair_ratios"] == [2.0, 4.0, 1.5] and row["pair_ratio_median"] == 2.0
    assert (row["pair_ratio_min"], row["pair_ratio_max"]) == (1.5, 4.0)
    # a figure the reference never printed is reported on the current side alone
    alone = _figure("a.ideal_rtf", {"current": [{"a": {"ideal_rtf": 5.0}}], "reference": [{"a": {}}]})
    assert alone["current_median"] == 5.0 and alone["reference_median"] is None and alone["ratio"] is None
    assert pick({"counts": {"50": {"bus_rtf": 0.6}}}, "counts.50.bus_rtf") == 0.6
    assert pick({"flying": True}, "flying") is None


@pytest.mark.slow
def test_bench_vehicles_against_head_alternates_both_sides():
    before = set(Path(tempfile.gettempdir()).glob("skyground-ref-*"))
    report = compare(["bench", "vehicles"], ["--json", "--counts", "1", "--sim-s", "0.3"],
                     ["counts.1.bus_rtf", "counts.1.physics_ms_per_step"], "HEAD", pairs=2)
    rtf = report["figures"]["counts.1.bus_rtf"]
    assert len(rtf["current_runs"]) == len(rtf["reference_runs"]) == 2
    assert all(x > 0.2 for x in rtf["current_runs"] + rtf["reference_runs"]), rtf
    assert rtf["ratio"] == pytest.approx(rtf["current_median"] / rtf["reference_median"], rel=1e-2)
    assert report["reference"]["reference_dropped_options"] == []
    assert len(report["load_average_1min"]) == 3
    assert set(Path(tempfile.gettempdir()).glob("skyground-ref-*")) <= before  # export removed


def test_bench_vehicles_refuses_counts_beyond_the_mavlink_ids():
    result = run_cli("bench", "vehicles", "--counts", "10,255")
    assert result.returncode == 2 and "--counts of 1 to 254" in result.stderr
