"""The simulations of Sec. 2.5 (lift-sim2d, lift-sim3d) and the Sec. 2.5.2 comparisons
(lift-unknown-mass, lift-no-estimator): geometric controller through body-rate setpoints,
sim2d and sim3d on the in-process bus (same participants and delivery rule as the
multi-process bus), the two comparisons from their multi-process runs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from bridge.local_bus import LocalBus
from bridge.scenario import load
from conftest import read_summary

pytestmark = pytest.mark.slow

SYSTEM_MASS = 0.531 + 0.178  # m_q + m_l
SCENARIOS = ("lift-sim2d", "lift-sim3d", "lift-unknown-mass", "lift-no-estimator")


# judged here from runs test_lift_scenarios.py judges too: one multi-process run each per
# session (conftest.py); both buses give the same bytes (test_local_bus.py)
SHARED = ("lift-unknown-mass", "lift-no-estimator")


@pytest.fixture(scope="module")
def runs(tmp_path_factory, bundled_bus_run):
    out = {}
    for name in SCENARIOS:
        if name in SHARED:
            folder = bundled_bus_run(name)[0]
            summary = read_summary(folder)
            assert summary["error"] is None, summary["error"]
        else:
            folder = tmp_path_factory.mktemp(name)
            outcome = LocalBus(load(name), folder).run()
            assert outcome.error is None, outcome.error
            summary = outcome.summary
        parts = summary["participants"]
        out[name] = (folder, parts["lift"], parts["quad1"]["vehicles"]["quad1"])
    return out


def _physics_times(lift, vehicle):
    """Maneuver times of the physics' load-mode changes: first taut, final Pull, final Raise."""
    t0 = lift["maneuver_start_s"]
    changes = [(c["t_s"] - t0, c["to"]) for c in vehicle["load_transitions"]["changes"]]
    last = {mode: t for t, mode in changes}
    return changes[0][0], last.get("PULL"), last["RAISE"]


def test_sim2d_transitions_near_sec_2_5_1_and_load_lifted(runs):
    folder, s, vehicle = runs["lift-sim2d"]
    # Sec. 2.5.1: Setup -> Pull ~4 s, Pull -> Raise ~6.8 s, about 11 s in all
    assert s["pull_after_start_s"] == pytest.approx(4.0, abs=0.2)
    assert s["raise_after_start_s"] == pytest.approx(6.8, abs=0.2)
    taut, pull, lift_off = _physics_times(s, vehicle)
    assert s["pull_after_start_s"] < taut < pull < lift_off == pytest.approx(6.8, abs=0.2)
    assert s["lifted"] and s["lifted_after_start_s"] < 11.0
    assert max(abs(e) for e in s["final_load_error_m"]) < 0.01
    # planar: the vehicle never leaves the x-z plane
    with open(folder / "lift.csv") as f:
        y = np.array([float(r["y_m"]) for r in csv.DictReader(f)])
    assert np.abs(y).max() < 1e-6
    assert s["max_load_swing_m"][1] < 1e-6
    # a gentle cable collision: (2.14) far below the text's 0.052 N s (docs/lift.md says why)
    assert 0.0 < s["cable_impulse_n_s"] < 0.02
    assert "estimated_mass_kg" not in s           # Sec. 2.5.1 runs no estimator


def test_sim3d_transitions_near_sec_2_5_2_with_the_estimate(runs):
    _, s, vehicle = runs["lift-sim3d"]
    # Sec. 2.5.2: Setup -> Pull 7.83 s, Pull -> Raise 8.62 s, about 14 s in all
    assert s["pull_after_start_s"] == pytest.approx(7.83, abs=0.2)
    assert s["raise_after_start_s"] == pytest.approx(8.62, abs=0.2)
    taut, _, lift_off = _physics_times(s, vehicle)
    assert s["pull_after_start_s"] < taut < lift_off < s["raise_after_start_s"] + 0.2
    assert s["lifted"] and s["lifted_after_start_s"] < 14.0
    assert s["estimated_mass_kg"] == pytest.approx(SYSTEM_MASS, rel=0.01)
    assert max(abs(e) for e in s["final_load_error_m"]) < 0.01
    assert s["refused_commands"] == [] and s["imu_missing"] == 0
    assert vehicle["mavlink"]["rejected_setpoints"] == 0


def test_unknown_mass_lifts_on_the_estimate_later_than_the_mass_guard(runs):
    _, s, _ = runs["lift-unknown-mass"]
    sim3d = runs["lift-sim3d"][1]
    assert s["estimated_mass_kg"] == pytest.approx(SYSTEM_MASS, rel=0.05)
    assert s["lifted"] is True
    # without m_l the lift-off is seen by the load leaving the ground (eps = 1 cm), not (2.16)
    assert s["raise_after_start_s"] > sim3d["raise_after_start_s"]


def test_no_estimator_does_not_lift_in_the_time(runs):
    folder, s, _ = runs["lift-no-estimator"]
    unknown = runs["lift-unknown-mass"][1]
    assert unknown["maneuver_duration_s"] == s["maneuver_duration_s"]
    assert s["lifted"] is False and unknown["lifted"] is True
    # (2.33) with m~ = m_q in Raise: the pair sags m_l g / K_p,z = 1.746 / 4.779 = 0.37 m below
    assert s["final_load_error_m"][2] == pytest.approx(0.365, abs=0.03)
    assert "estimated_mass_kg" not in s
    assert "lift_mass.png" not in s["plots"] and (folder / "lift_z.png").stat().st_size > 0
