"""The relays summary from a hand-made record: targets, clearances, collisions, distances,
connectivity, deliveries."""

from __future__ import annotations

import numpy as np
import pytest

from bridge.schemas.net import Medium, PayloadRx
from mission.relays.obstacles import ConvexObstacle, TargetRegion, World
from mission.relays.summary import Record, summarize

WORLD = World((-2.0, 2.0, -2.0, 2.0, 1.5), np.array([-1.75, 1.75]),
              (ConvexObstacle.make("o", [[0.5, -0.5], [1.0, -0.5], [1.0, 0.5], [0.5, 0.5]]),),
              (TargetRegion("t1", np.array([-1.0, -1.0])), TargetRegion("t2", np.array([1.5, 1.5]))), "test")
R = 0.05  # footprint circle radius


def _record() -> Record:
    rec = Record(("a", "b"), ("r",))
    path_a = [[0.0, 0.0], [-0.5, -0.5], [-0.8, -0.9], [0.45, 0.0], [0.0, 0.0]]   # t1 at step 2, then touches o
    path_b = [[0.0, 0.3], [0.0, 0.3], [0.0, 0.3], [0.0, 0.3], [0.05, 0.0]]      # overlaps a at step 4
    relay = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    for k in range(5):
        sensors = np.array([[*path_a[k], 0.0], [*path_b[k], 0.0]])
        rec.add(1_000_000 * (k + 1), sensors, np.array([relay[k]]), 1.0 if k != 3 else 0.5)
    rec.start_us = 2_000_000
    rec.delivered(PayloadRx(0, "a", "base", Medium.RF, 2, 100, 0, 30_000, b""))
    rec.delivered(PayloadRx(1, "relay", "base", Medium.RF, 1, 50, 0, 10_000, b""))  # not a sensor
    return rec


def test_summary_of_a_hand_made_record():
    s = summarize(_record(), WORLD, delta_r=1.0, d_osens=0.25, footprint_radius_m=R)
    assert s["mission_start_s"] == 2.0
    assert s["targets"]["t1"]["first_sensed_s"] == pytest.approx(3.0)   # step at t = 3 s, start 2 s
    assert s["targets"]["t1"]["first_sensed_after_start_s"] == pytest.approx(1.0)
    assert s["targets"]["t1"]["by"] == "a"
    assert s["targets"]["t2"]["first_sensed_s"] is None and s["all_targets_sensed"] is False
    # a at 0.45 from the square's west face (x = 0.5): clearance 0.05 - R = 0.0 -> contact
    assert s["min_sensor_obstacle_clearance_m"] == pytest.approx(0.0, abs=1e-9)
    assert s["collisions"] == {"sensor_sensor": 1, "sensor_obstacle": 1}
    assert s["min_sensor_sensor_clearance_m"] == pytest.approx(0.05 - 2 * R)
    # relay over the origin: a at (-0.8, -0.9) is 1.204 m away in x-y
    assert s["max_relay_sensor_distance_m"] == pytest.approx(np.hypot(0.8, 0.9), abs=1e-4)
    assert s["relay_sensor_below_delta_r"] is False
    assert s["max_relay_sensor_distance_3d_m"] == pytest.approx(np.sqrt(0.8**2 + 0.9**2 + 1.0), abs=1e-4)
    assert s["def_3_3_connected_fraction"] == pytest.approx(0.75)          # 3 of the 4 mission steps
    assert s["connectivity_index"] == {"mean": pytest.approx(0.875), "min": 0.5, "connected_fraction": 0.75}
    assert s["bytes_delivered_to_base"] == {"a": 100, "b": 0}
    assert s["delivery_latency_mean_s"] == pytest.approx(0.03)


def test_fig_3_3_plots_are_written(tmp_path):
    from mission.relays.plots import write_plots

    paths = write_plots(_record(), WORLD, 1.0, 0.25, tmp_path, "m", {"t1": 1.0})
    assert [p.name for p in paths] == ["m_paths.png", "m_distances.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
