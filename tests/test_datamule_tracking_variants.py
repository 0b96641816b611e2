"""Data mule Part A (docs/datamule.md), variants: the rover receiver at a realistic speed, and the
multi-process bus giving the in-process run's bytes (test_datamule_tracking.py has the
filter, the controller and the optical-tracking run's checks)."""

from __future__ import annotations

import pytest

from conftest import read_summary, run_cli

pytestmark = pytest.mark.slow


def test_rover_receiver_at_a_realistic_speed(tmp_path):
    """optical-tracking-rover: the OctoRoACH at 0.5 m/s is caught within seconds and kept."""
    folder = tmp_path / "rover"
    result = run_cli("run", "optical-tracking-rover", "--in-process", "--no-progress", "--out", str(folder),
                     timeout=300.0)
    assert result.returncode == 0, result.stderr
    s = read_summary(folder)["participants"]
    assert s["drive"]["refused_commands"] == [] and s["drive"]["speed_m_s"]["max"] <= 0.5 + 1e-9
    t = s["track"]
    assert t["stays_in_cone"] is True and t["t_s"] < 4.0
    assert t["downlink"]["min_mbps"] >= 10.0


def test_multi_process_run_gives_the_same_bytes(optical_tracking_run, tmp_path):
    """The same participants on the zenoh bus for 3 s: their time series and tlog are the
    first bytes of the in-process run's (lockstep, same seed, same bytes)."""
    folder = optical_tracking_run   # the full in-process run (conftest.py)
    bus = tmp_path / "bus"
    result = run_cli("run", "optical-tracking", "--duration", "3", "--no-progress", "--out", str(bus),
                     timeout=300.0)
    assert result.returncode == 0, result.stderr
    assert read_summary(bus)["completed"] is True
    for name in ("track.csv", "track_optical.csv", "tx.csv", "rx.csv", "tx.tlog", "channel_graph.csv"):
        short, full = (bus / name).read_bytes(), (folder / name).read_bytes()
        assert len(short) > 1000 and full.startswith(short), name
