"""relay-single, Sec. 3.1.3, as a whole run: every sensor kept within delta_r, both
targets sensed in order without collision, the channel's figures and outputs.

The in-process run (60-70 s on the project's loaded 2-core VM) carries these checks; a
run of the first 10 s on each bus (slow) checks that the same participants on the zenoh
bus give the same bytes and figures.
"""

from __future__ import annotations

import pytest

from conftest import BUS_RUNS_SHORT_S, read_summary, run_cli

DELTA_R = 1.0


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    folder = tmp_path_factory.mktemp("relay-single") / "run"
    result = run_cli("run", "relay-single", "--in-process", "--out", str(folder), "--no-progress", timeout=300.0)
    assert result.returncode == 0, result.stderr
    summary = read_summary(folder)
    assert summary["completed"] is True
    return folder, summary["participants"]


@pytest.mark.slow
def test_relay_keeps_every_sensor_within_delta_r(in_process):
    _, s = in_process
    m = s["monitor"]
    assert m["mission_start_s"] is not None and m["mission_start_s"] < 5.0   # the relay reached its height
    assert m["max_relay_sensor_distance_m"] < DELTA_R
    assert m["relay_sensor_below_delta_r"] is True
    assert m["def_3_3_connected_fraction"] == 1.0
    assert 0.9 < m["relay_height_m"]["min"] and m["relay_height_m"]["max"] < 1.1


@pytest.mark.slow
def test_both_targets_sensed_in_order_without_collision(in_process):
    _, s = in_process
    m = s["monitor"]
    assert m["all_targets_sensed"] is True
    t1, t2 = (m["targets"][t]["first_sensed_after_start_s"] for t in ("tau1", "tau2"))
    assert 0.0 < t1 < t2
    # the dissertation's ~35 s and ~47 s (Sec. 3.1.3); the sensors' pace is chosen from them,
    # the paths and the potential fields are not
    assert 20.0 < t1 < 40.0 and 35.0 < t2 < 55.0
    # the controllers switched targets when the exact states say the target was sensed
    # (they see mocap: one sample late, millimetre noise)
    for name in ("sensor0", "sensor1", "sensor2"):
        switched = s[name]["targets_switched_after_start_s"]
        assert switched == pytest.approx([t1, t2], abs=0.1)
        # the same instants in sim time, as the monitor's first_sensed_s
        assert s[name]["targets_switched_s"] == pytest.approx(
            [m["targets"][t]["first_sensed_s"] for t in ("tau1", "tau2")], abs=0.1)
        assert s[name]["offboard"] is True and s[name]["refused_commands"] == []
    assert m["collisions"] == {"sensor_sensor": 0, "sensor_obstacle": 0}
    assert m["min_sensor_sensor_clearance_m"] > 0.0
    assert m["min_sensor_obstacle_clearance_m"] > 0.0
    assert m["sensors_stayed_in_workspace"] is True


@pytest.mark.slow
def test_channel_figures_and_outputs(in_process):
    folder, s = in_process
    m = s["monitor"]
    c = m["connectivity_index"]
    assert 0.0 <= c["min"] <= c["mean"] <= 1.0 and 0.0 <= c["connected_fraction"] <= 1.0
    # every sensor's reports reached the base station through the modelled RF links
    assert all(b > 0 for b in m["bytes_delivered_to_base"].values())
    sent = sum(s[n]["reports_sent"] for n in ("sensor0", "sensor1", "sensor2"))
    assert m["bytes_delivered_to_base_total"] <= 100 * sent
    assert s["relay_ctl"]["phase"] == "flying" and s["relay_ctl"]["refused_commands"] == []
    for stem in ("monitor.csv", "monitor_paths.png", "monitor_distances.png", "relay.tlog"):
        assert (folder / stem).stat().st_size > 0


def test_a_controller_parameter_out_of_range_is_refused_before_the_run(tmp_path):
    result = run_cli("run", "relay-single", "--set", "sensor0.d_ocol=0.6", "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    assert "d_ocol" in result.stderr and "delta_r / 2" in result.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
@pytest.mark.usefixtures("no_leftover_processes")
def test_multi_process_bus_gives_the_in_process_figures(relay_single_bus_run, tmp_path):
    """Both buses for the first 10 s: every file and every participant's figures equal.

    Lockstep delivery is the same at every step, so 10 s prove what the whole 70 s would
    (the whole run on the zenoh bus took 60-90 s here); the in-process acceptance above is the
    full mission. The bus run is test_bundled_scenarios.py's smoke run too (conftest.py, which
    checks that it leaves no process behind).
    """
    out = {"mp": relay_single_bus_run, "local": tmp_path / "local"}
    result = run_cli("run", "relay-single", "--duration", BUS_RUNS_SHORT_S["relay-single"], "--out",
                     str(out["local"]), "--no-progress", "--in-process", timeout=600.0)
    assert result.returncode == 0, result.stderr

    def files(folder):
        return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
                if p.is_file() and p.parts[len(folder.parts)] != "logs" and p.name != "summary.json"}

    mp, local = files(out["mp"]), files(out["local"])
    assert sorted(mp) == sorted(local) and "monitor.csv" in mp and "relay.tlog" in mp
    assert [name for name in mp if mp[name] != local[name]] == []
    parts = [read_summary(out[bus])["participants"] for bus in ("mp", "local")]
    assert parts[0] == parts[1]
    m = parts[0]["monitor"]
    # the window covers the mission, not only the take-off: reports reached the base over RF
    assert m["mission_start_s"] is not None and all(b > 0 for b in m["bytes_delivered_to_base"].values())
