"""``datamule`` (Sec. 4.3.4, first set) as a whole in-process run: the mule
reaches optical range, hovers over the sensor and receives its 50 MB.

The real participants: the lab quadrotor flown over MAVLink, the channel service's RF and
optical links, the sensor's store sending over optical, the mule's mission. 32 simulated
seconds cover the takeoff (3 s), settle (3 s), the search (optical range at ~21 s of it)
and the upload; the full 60 s scenario and the sweep are in docs/datamule.md (Part B).
"""

from __future__ import annotations

import csv

import pytest

from conftest import read_summary, run_cli

pytestmark = pytest.mark.slow

TAU_OW_DBM = -25.0
DATA_BYTES = 50_000_000


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("datamule") / "run"
    result = run_cli("run", "datamule", "--in-process", "--duration", "32", "--out", str(folder),
                     "--no-progress", timeout=300.0)
    assert result.returncode == 0, result.stderr
    summary = read_summary(folder)
    assert summary["completed"] is True
    return folder, summary["participants"]


def test_mule_reaches_optical_range_and_holds_hover_over_the_sensor(run):
    _, s = run
    m = s["datamule"]
    assert m["failure_reason"] is None
    assert m["refused_commands"] == []
    assert m["start_m"] == pytest.approx([-5.0, 5.0, 5.0], abs=0.1)     # the start of Sec. 4.3.4
    assert m["t_optical_detected_s"] is not None and m["t_threshold_s"] is not None
    assert 5.0 < m["optical_detected_after_search_start_s"] <= m["threshold_after_search_start_s"] < 26.0
    assert m["t_threshold_s"] == pytest.approx(m["search_start_s"] + m["threshold_after_search_start_s"], abs=1e-6)
    # after O passed tau_OW the mule hovers: the light never lost, the mule within the
    # detector's 30 deg field of view above the sensor, clear of the ground. (4.47) has no
    # hysteresis: braking, O touches tau_OW once and the search runs for ~0.8 s, then the
    # hover holds to the end (the last 2 s below)
    assert m["hover"]["fraction_after_threshold"] > 0.5
    o = m["optical_after_convergence_dbm"]
    assert o["dark_samples"] == 0 and o["mean_of_average_o"] > TAU_OW_DBM
    height = m["hover"]["height_after_threshold_m"]
    assert 1.0 < height["min"] and height["max"] < 2.9                 # -25 dBm is 2.8 m straight up
    assert m["hover"]["max_delta_xy_after_threshold_m"] < 0.58 * height["max"]   # tan 30 deg
    assert m["touched_ground_s"] is None
    # (4.48): close over the sensor in x-y, and lower than the start
    assert m["eps_xy"] < 0.1 and m["eps_z"] < 0.6


def test_hover_holds_to_the_end(run):
    folder, _ = run
    rows = list(csv.DictReader((folder / "datamule.csv").open()))
    last = [r for r in rows if float(r["t_s"]) > float(rows[-1]["t_s"]) - 2.0]
    assert len(last) >= 199 and all(r["hover"] == "1" for r in last)
    assert all(float(r["o_dbm"]) > TAU_OW_DBM for r in last)


def test_sensor_uploads_its_50_mb_over_the_optical_link(run):
    _, s = run
    up = s["datamule"]["upload"]
    assert up["complete"] is True
    assert up["bytes_delivered"] == up["bytes_expected"] == DATA_BYTES
    assert up["requested_s"] >= s["datamule"]["t_threshold_s"]
    assert 0.0 < up["duration_s"] < 2.0                                 # ~1 Gbit/s at -24 dBm, (4.9)
    sensor = s["sensor_data"]
    assert sensor["bytes_handed_to_radio"] == DATA_BYTES and sensor["chunks_sent"] == 50
    links = {(row["src"], row["dst"], row["medium"]): row for row in s["channel"]["links"]}
    assert links[("sensor", "mule", "optical")]["bytes_delivered"] == DATA_BYTES   # carried by the channel
    assert links[("sensor", "mule", "optical")]["bytes_dropped"] == 0.0
    assert links[("mule", "sensor", "optical")]["bytes_delivered"] > 0             # the request, uplink


def test_outputs_and_figures(run):
    folder, _ = run
    for name in ("datamule.csv", "mule.csv", "mule.tlog", "datamule_fig_4_15.png", "datamule_fig_4_16.png"):
        assert (folder / name).stat().st_size > 0, name
