"""The several-relays scenarios in process: learners, springs, exchange over the channel."""

import json

import numpy as np
import pytest

from bridge.local_bus import LocalBus
from bridge.scenario import apply_overrides, load

RELAYS = ("r1_learn", "r2_learn", "r3_learn")


def run(tmp_path, name, *sets, duration_s=10.0):
    scenario = apply_overrides(load(name), [f"duration_s={duration_s}", "monitor.plots=false", *sets])
    LocalBus(scenario, tmp_path).run()
    return json.loads((tmp_path / "summary.json").read_text())["participants"]


@pytest.fixture(scope="module")
def cooperative(tmp_path_factory):
    # 14 s: past the head-on crossing of sensors-1 and sensors-3 (~4.8 s after deployment)
    return run(tmp_path_factory.mktemp("coop"), "relays-cooperative", duration_s=14.0)


@pytest.mark.slow
def test_every_relay_learns_every_quarter_second(cooperative):
    for name in RELAYS:
        relay = cooperative[name]
        assert relay["phase"] == "flying" and relay["refused_commands"] == []
        assert relay["learning_steps"] == 24  # 8.0 s .. 13.75 s, every 0.25 s (Sec. 3.2.5)
        ex = relay["q_exchange"]
        assert ex["sent"] == 48  # one table to each of its two relay neighbours per step
        assert ex["received"] + ex["lost"] <= ex["sent"] and ex["rejected"] == 0


@pytest.mark.slow
def test_relays_in_range_deliver_their_tables(cooperative):
    # relays 1.2-1.5 m apart at 1 m height: their links are RSS-only and strong
    assert sum(cooperative[n]["q_exchange"]["lost"] for n in RELAYS) == 0
    team = cooperative["team"]
    assert 0.0 < team["c_min"] <= team["c_mean"] <= 1.0 and team["steps"] == 599
    assert team["min_relay_relay_distance_m"] > 0.5


@pytest.mark.slow
def test_sensors_never_touch_each_other_or_an_obstacle(cooperative):
    # (3.8) and (3.10) measured from the platforms' circles put both barriers at contact
    monitor = cooperative["monitor"]
    assert monitor["collisions"] == {"sensor_obstacle": 0, "sensor_sensor": 0}
    assert monitor["min_sensor_sensor_clearance_m"] > 0.0
    assert monitor["min_sensor_obstacle_clearance_m"] > 0.0


@pytest.mark.slow
def test_a_cut_link_loses_the_update(tmp_path):
    # relays' vicinity shrunk to 0.3 m: no relay-relay link, every table is lost
    parts = run(tmp_path, "relays-independent", "channel.vicinity.relays-0=0.3",
                "channel.vicinity.relays-1=0.3", "channel.vicinity.relays-2=0.3")
    for name in RELAYS:
        ex = parts[name]["q_exchange"]
        assert ex["received"] == 0 and ex["lost"] == ex["expected"] > 0
        assert parts[name]["w"] == 1.0


def test_bench_missions_refuses_an_unknown_mission():
    from conftest import run_cli

    result = run_cli("bench", "missions", "--missions", "lift,relay")
    assert result.returncode == 2 and "unknown mission(s) relay" in result.stderr
    result = run_cli("bench", "missions", "--relays-sim-s", "0")
    assert result.returncode == 2 and "--relays-sim-s must be > 0" in result.stderr


def test_fig_3_8_plots_both_sweeps_and_sums_the_exchange(tmp_path):
    from mission.relays import fig_3_8

    for mode, c in (("ind", 0.8), ("coop", 0.9)):
        sweep = tmp_path / mode
        (sweep / "timeseries").mkdir(parents=True)
        rows = ["t_s,n,c_mean,c_std"] + [f"{k * 0.1!r},2,{c!r},0.05" for k in range(61)]
        (sweep / "timeseries" / "team.csv").write_text("\n".join(rows) + "\n")
        metrics = {"participants.team.c_mean": {"mean": c, "std": 0.01, "min": c, "max": c, "values": [c, c]}}
        for relay in fig_3_8.RELAYS:
            metrics[f"participants.{relay}.q_exchange.lost"] = {"values": [1, 2]}
        (sweep / "aggregate.json").write_text(json.dumps({"seeds": [0, 1], "metrics": metrics}))
    t, mean, _ = fig_3_8.read_series(tmp_path / "ind")
    assert list(t) == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0] and mean[0] == 0.8
    out = tmp_path / "fig.png"
    assert fig_3_8.main([str(tmp_path / "ind"), str(tmp_path / "coop"), "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    summary = fig_3_8.summarize_sweep(tmp_path / "coop")
    assert summary["c_mean"]["mean"] == 0.9 and summary["q_exchange"]["lost"]["total"] == 9


@pytest.mark.slow  # ~3 s: matplotlib and scipy
def test_fig_3_8_pairs_the_arms_seed_by_seed(tmp_path):
    from scipy import stats

    from mission.relays import fig_3_8

    seeds = [0, 1, 2, 3]
    arms = {"hold": [1.0, 1.0, 1.0, 1.0], "ind": [0.80, 0.90, 0.85, 0.70], "coop": [0.82, 0.95, 0.84, 0.80]}
    for arm, values in arms.items():
        sweep = tmp_path / arm
        (sweep / "timeseries").mkdir(parents=True)
        rows = ["t_s,n,c_mean,c_std"] + [f"{k * 0.5!r},4,{float(np.mean(values))!r},0.05" for k in range(5)]
        (sweep / "timeseries" / "team.csv").write_text("\n".join(rows) + "\n")
        outside = [0.0, 0.3, 0.0, 0.0] if arm == "ind" else [0.0] * 4
        metrics = {"participants.team.c_mean": {"mean": 0, "std": 0, "min": 0, "max": 0, "values": values},
                   **{f"participants.{r}.max_outside_workspace_m": {"values": outside} for r in fig_3_8.RELAYS}}
        (sweep / "aggregate.json").write_text(json.dumps({"seeds": seeds, "metrics": metrics}))
    out, report = tmp_path / "fig.png", tmp_path / "paired.json"
    assert fig_3_8.main([str(tmp_path / "ind"), str(tmp_path / "coop"), "--hold", str(tmp_path / "hold"),
                         "--out", str(out), "--json", str(report), "--paired"]) == 0
    assert out.stat().st_size > 10_000
    result = json.loads(report.read_text())
    d = np.array(arms["coop"]) - np.array(arms["ind"])
    coop_ind = result["paired"]["c_mean"]["cooperative-independent"]
    assert coop_ind["mean"] == pytest.approx(d.mean()) and coop_ind["seeds"] == 4
    assert coop_ind["ci95"] == pytest.approx(list(stats.t.interval(0.95, 3, d.mean(), stats.sem(d))))
    assert (coop_ind["a_higher"], coop_ind["b_higher"]) == (3, 1)
    assert result["paired"]["c_mean"]["independent-hold"]["ci95"][1] < 0  # holding still wins here
    assert result["independent"]["workspace"]["trials_relay_outside"] == 1
    assert result["hold"]["workspace"]["max_outside_workspace_m"] == 0.0


def test_excursions_are_read_from_each_trials_references_and_flown_positions(tmp_path):
    from mission.relays import fig_3_8

    for seed, (ref_x, relay_y) in enumerate([(1.9, 1.5), (1.9, 2.2)]):
        folder = tmp_path / f"seed-{seed}"
        folder.mkdir()
        (folder / "summary.json").write_text("{}")
        (folder / "r1_learn.csv").write_text(f"t_s,q_ref_x_m,q_ref_y_m\n8.0,{ref_x},0.0\n8.25,2.0,-2.0\n")
        # 2.5 m during the deployment (before 8 s) does not count; after it, relay_y does
        (folder / "relays-0.csv").write_text(f"t_s,x_m,y_m\n5.0,0.0,2.5\n9.0,0.0,{relay_y}\n")
    got = fig_3_8.recorded_excursions(tmp_path, world="fig_3_5", start_s=8.0)
    assert got["trials"] == 2 and got["q_ref_max_outside_m"] == 0.0 and got["trials_q_ref_outside"] == 0
    assert got["relays_after_start_max_outside_m"] == pytest.approx(0.2)
    assert got["trials_relay_outside_after_start"] == 1
