"""Figures: ``--plot-format`` on both buses, ``skyground plot compare``, the sweep figure's
infeasible points (docs/figures.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bridge.figure_files import figure_path, save_figure, save_figure_to
from bridge.plot_compare import Series, run_labels
from bridge.trials import SweepPlan
from conftest import run_cli
from skyground.cli import main as skyground

MAGIC = {"png": (b"\x89PNG\r\n\x1a\n",), "pdf": (b"%PDF",), "svg": (b"<?xml", b"<svg")}
LIFT_FIGURES = ("lift_z", "lift_errors", "lift_mass")


@pytest.fixture(scope="module")
def short_lifts(tmp_path_factory):
    """``lift --duration 5`` (the lift phase starts at ~4 s), as PDF in process and as SVG
    on the multi-process bus: {"pdf": folder, "svg": folder}."""
    root = tmp_path_factory.mktemp("short-lifts")
    runs = {}
    for plot_format, extra in (("pdf", ("--in-process",)), ("svg", ())):
        out = root / plot_format
        result = run_cli("run", "lift", "--duration", "5", "--no-progress", "--plot-format", plot_format,
                         "--out", str(out), *extra, timeout=120.0)
        assert result.returncode == 0, result.stderr
        runs[plot_format] = out
    return runs


def _figure(plot_format: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [0, 1, 0], label="a line")
    ax.legend()
    return fig


@pytest.mark.parametrize("plot_format", ["png", "pdf", "svg"])
def test_a_figure_is_saved_in_its_format_with_the_same_bytes_every_time(tmp_path, plot_format):
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
    first = save_figure(_figure(plot_format), tmp_path / "a" / "fig", plot_format)
    second = save_figure(_figure(plot_format), tmp_path / "b" / "fig", plot_format)
    assert first.name == f"fig.{plot_format}"
    assert first.read_bytes().startswith(MAGIC[plot_format])
    assert first.read_bytes() == second.read_bytes()  # no date, no version, fixed SVG ids


def test_a_file_name_names_the_format_or_is_refused(tmp_path):
    assert save_figure_to(_figure("pdf"), tmp_path / "x.pdf").read_bytes().startswith(b"%PDF")
    with pytest.raises(ValueError, match=r"\.png, \.pdf, \.svg"):
        save_figure_to(_figure("png"), tmp_path / "x.jpg")
    with pytest.raises(ValueError, match="plot format"):
        figure_path(tmp_path / "x", "eps")


@pytest.mark.slow
@pytest.mark.parametrize("plot_format", ["pdf", "svg"])
def test_plot_format_writes_every_figure_of_a_run_in_that_type(short_lifts, plot_format):
    out = short_lifts[plot_format]
    for stem in LIFT_FIGURES:
        assert (out / f"{stem}.{plot_format}").read_bytes()[:5].startswith(MAGIC[plot_format]), stem
    assert not list(out.glob("*.png"))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["participants"]["lift"]["plots"] == [f"{stem}.{plot_format}" for stem in LIFT_FIGURES]


@pytest.mark.slow
def test_the_plot_format_leaves_the_data_alone(short_lifts):
    # the same run, two formats and two buses: the CSVs are the same bytes
    for name in ("lift.csv", "quad1.csv"):
        assert (short_lifts["pdf"] / name).read_bytes() == (short_lifts["svg"] / name).read_bytes(), name


@pytest.mark.slow
def test_plot_compare_draws_two_runs_on_one_axis(short_lifts, tmp_path, capsys, monkeypatch):
    out = tmp_path / "compare.svg"
    runs = [str(short_lifts["pdf"]), str(short_lifts["svg"])]
    code = skyground(["plot", "compare", *runs, "--series", "quad1.csv:z_m", "--series", "lift:mass_estimate_kg",
                      "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert capsys.readouterr().out.strip() == str(out)
    assert out.read_bytes().startswith(MAGIC["svg"])
    # the default series (the vehicle's height) into the default folder, as --plot-format says
    monkeypatch.chdir(tmp_path)
    assert skyground(["plot", "compare", *runs, "--plot-format", "pdf"]) == 0, capsys.readouterr().err
    assert (tmp_path / "runs" / "plots" / "compare.pdf").read_bytes().startswith(b"%PDF")


@pytest.mark.slow
@pytest.mark.parametrize("args, words", [
    (["--series", "quad1.csv:zm"], "quad1.csv: no column 'zm'; did you mean 'z_m'?"),
    (["--series", "quad2.csv:z_m"], "no quad2.csv (its CSVs: lift.csv, quad1.csv)"),
    (["--series", "quad1.csv"], "--series quad1.csv: write it as CSV:COLUMN"),
    (["--out", "x.jpg"], "--out x.jpg: the file name must end in .png, .pdf, .svg"),
])
def test_plot_compare_refuses_bad_input_in_one_line(short_lifts, tmp_path, args, words, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert skyground(["plot", "compare", str(short_lifts["pdf"]), str(short_lifts["svg"]), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.rglob("*.*"))  # nothing drawn


@pytest.mark.slow
def test_plot_compare_names_a_missing_run(short_lifts, tmp_path, capsys):
    assert skyground(["plot", "compare", str(short_lifts["pdf"]), str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err.strip() == f"skyground plot compare: {tmp_path / 'nope'}: no such run folder"


def test_runs_are_named_by_folder_or_by_path_when_two_folders_share_a_name(tmp_path):
    assert run_labels([tmp_path / "a" / "run", tmp_path / "b" / "other"]) == ["run", "other"]
    assert run_labels([tmp_path / "a" / "run", tmp_path / "b" / "run"]) == [str(tmp_path / "a" / "run"),
                                                                          str(tmp_path / "b" / "run")]
    assert Series.parse("team:c") == Series("team.csv", "c")


def test_a_sweep_passes_its_plot_format_to_every_trial(tmp_path):
    plan = SweepPlan(scenario="lift", assignments=(), in_process=True, seeds=(0,), mine=(0,), out_dir=tmp_path,
                     timeout_s=60.0, resume=False, plot_format="svg")
    command = plan.command(0)
    assert command[command.index("--plot-format") + 1] == "svg"
    assert "--plot-format" not in SweepPlan(**{**plan.__dict__, "plot_format": "png"}).command(0)


def test_the_api_refuses_an_unknown_plot_format_before_anything_runs(tmp_path):
    import skyground
    from bridge.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="plot_format='eps': choose one of png, pdf, svg"):
        skyground.open("lift", out=tmp_path / "run", plot_format="eps")
    assert not (tmp_path / "run").exists()


def test_the_coalition_figure_does_not_depend_on_the_order_of_the_resources(tmp_path):
    # the multi-process bus hands the planner its tables with sorted keys, the in-process
    # bus in the scenario's order: the same coalition must give the same figure
    from mission.coalition.figures import write_coalition_figure
    from mission.coalition.model import Problem
    from mission.coalition.solution import heuristic

    W = np.array([[2.0, 0.25], [0.0, 2.0], [1.0, 1.0]])
    figures = []
    for k, (columns, resources) in enumerate((([0, 1], ("sensing", "radio")), ([1, 0], ("radio", "sensing")))):
        problem = Problem(np.array([3.0, 2.0])[columns], W[:, columns], ("a", "b", "c"), resources)
        (tmp_path / str(k)).mkdir()
        figures.append(write_coalition_figure(heuristic(problem), "task", tmp_path / str(k), "planner").read_bytes())
    assert figures[0] == figures[1]
