"""`skyground bench bus`: both loops really run, and the report gives the bus and raw rates
and their ratio per count."""

from __future__ import annotations

import json

import pytest

from conftest import run_cli
from bridge.bench_bus import run_bench

pytestmark = [pytest.mark.slow, pytest.mark.bench, pytest.mark.usefixtures("no_leftover_processes")]


def test_bench_reports_bus_and_raw_rates_per_count():
    report = run_bench([1, 2], steps=100, repeats=2)
    assert set(report["counts"]) == {"1", "2"}
    for figures in report["counts"].values():
        assert figures["bus_steps_per_s"] > 100 and figures["raw_steps_per_s"] > 100
        assert figures["ratio"] == pytest.approx(figures["bus_steps_per_s"] / figures["raw_steps_per_s"], rel=1e-2)
        assert figures["bus_median_steps_per_s"] <= figures["bus_steps_per_s"]
        assert figures["raw_median_steps_per_s"] <= figures["raw_steps_per_s"]


def test_cli_prints_the_json():
    result = run_cli("bench", "bus", "--json", "--counts", "1", "--steps", "50", "--repeats", "1", timeout=120.0)
    assert result.returncode == 0, result.stderr
    assert set(json.loads(result.stdout)["counts"]["1"]) >= {"bus_steps_per_s", "raw_steps_per_s", "ratio"}
