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


def test_multi_process_run_gives_the_same_bytes(optical_tracking_run, optical_tracking_bus_run):
    """The same participants on the zenoh bus for 3 s: their time series and tlog are the
    first bytes of the in-process run's (lockstep, same seed, same bytes)."""
    folder = optical_tracking_run   # the full in-process run (conftest.py)
    bus = optical_tracking_bus_run  # `--duration 3` on the bus, test_bundled_scenarios.py's smoke run too
    assert read_summary(bus)["completed"] is True
    for name in ("track.csv", "track_optical.csv", "tx.csv", "rx.csv", "tx.tlog", "channel_graph.csv"):
        short, full = (bus / name).read_bytes(), (folder / name).read_bytes()
        assert len(short) > 1000 and full.startswith(short), name


IDEAL = ("tx.realism=ideal", "track.drag_compensation_n_s_per_m=0", "track.form_drag_compensation_kg_per_m=0")
PRINTED = ("track.approach_margin_m=0", "track.max_approach_speed_m_s=inf", "track.point_outside_cone=false")


def _track(tmp_path, name, assignments):
    folder = tmp_path / name
    sets = [arg for a in assignments for arg in ("--set", a)]
    result = run_cli("run", "optical-tracking", "--in-process", "--no-progress", "--out", str(folder),
                     "--set", "track.plots=false", *sets, timeout=300.0)
    assert result.returncode == 0, result.stderr
    return read_summary(folder)["participants"]["track"]


def test_ideal_column_and_the_printed_algorithm_on_the_quadrotor(optical_tracking_run, tmp_path):
    """docs/datamule.md's t_s breakdown, flown rows: on ideal (no drag, the dissertation's
    vehicle setting, the documented --set) the Hummingbird is caught in the cone well
    before the lab run and keeps B >= B_min; Alg. 4.5 as printed (margin 0, (4.22)
    unbounded, line 12) runs on the same quadrotor and never stays in the cone."""
    lab = read_summary(optical_tracking_run)["participants"]["track"]
    ideal = _track(tmp_path, "ideal", IDEAL)
    assert ideal["stays_in_cone"] is True and ideal["downlink"]["min_mbps"] >= 10.0
    assert ideal["t_s"] < lab["t_s"] - 1.5
    printed = _track(tmp_path, "printed", IDEAL + PRINTED)
    assert printed["stays_in_cone"] is False and printed["t_s"] is None
