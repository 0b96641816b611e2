"""`skyground bench bus --tls`: the secure bus measured beside the plain one, same invocation."""

from __future__ import annotations

import json

import pytest

from conftest import run_cli

pytestmark = [pytest.mark.slow, pytest.mark.bench, pytest.mark.usefixtures("no_leftover_processes")]


def test_bench_bus_tls_reports_the_secure_rate_beside_the_plain_ones():
    result = run_cli("bench", "bus", "--json", "--tls", "--counts", "2", "--steps", "100", "--repeats", "1",
                     timeout=180.0)
    assert result.returncode == 0, result.stderr
    row = json.loads(result.stdout)["counts"]["2"]
    for key in ("bus_steps_per_s", "tls_steps_per_s", "plain_tick_steps_per_s"):
        assert row[key] > 50, key
    assert row["tls_ratio"] == pytest.approx(row["tls_steps_per_s"] / row["bus_steps_per_s"], rel=1e-2)
    assert row["tls_tick_ratio"] == pytest.approx(row["tls_steps_per_s"] / row["plain_tick_steps_per_s"], rel=1e-2)
