"""Link-budget CLI, bench function and contour plots."""

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from channel.bench import measure
from channel.link_budget import add_link_parser, run
from channel.plots import figure_4_2, optical_strength_grid
from channel.params import load_optical


def _parse(argv):
    parser = argparse.ArgumentParser()
    add_link_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


def test_link_optical_json(capsys):
    assert run(_parse(["link", "optical", "--bitrate", "10e6", "--pointing-error-deg", "25"])) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["range_m"] == pytest.approx(3.67, rel=0.01)
    assert out["cone_height_m"] == pytest.approx(2.59, rel=0.01)
    assert out["cone_radius_m"] == pytest.approx(2.59, rel=0.01)


def test_link_overrides_change_the_answer(capsys):
    run(_parse(["link", "optical", "--bitrate", "10e6", "--tx-power-w", "0.12"]))
    quadrupled = json.loads(capsys.readouterr().out)["range_m"]
    assert quadrupled == pytest.approx(4.05 * 2, rel=0.01)  # d ~ sqrt(P), (4.10)


def test_link_rf_standalone_module():
    out = subprocess.run([sys.executable, "-m", "channel.link_budget", "rf", "--distance", "3"],
                         capture_output=True, text=True, check=True).stdout
    assert json.loads(out)["rss_db"] == pytest.approx(-12.22 - 40.05 - 25 * np.log10(3), abs=0.02)


def test_bad_preset_is_a_one_line_error(capsys):
    assert run(_parse(["link", "rf", "--distance", "3", "--preset", "nope"])) == 2
    assert "nope" in capsys.readouterr().err


@pytest.mark.bench
def test_bench_returns_seconds_per_step():
    t = measure(5, steps=3)
    assert 0.0 < t < 1.0


def test_fig_4_14_ow_is_blank_outside_the_fov():
    p = load_optical("optical_table_4_3")
    x = np.array([0.0, 2.0, 4.0])
    grid = optical_strength_grid(p, x, x, "xy", height_m=5.0)  # FOV 30 deg: r <= 2.89 m at 5 m
    assert np.isfinite(grid[0, 0]) and np.isnan(grid[0, 2])


def test_figure_4_2_writes_png(tmp_path):
    path = figure_4_2(load_optical(), tmp_path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
