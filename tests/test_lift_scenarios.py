"""The five bundled lift scenarios as real multi-process runs: experiment 1 within
its bounds, and what each variant changes (a later raise without switching, more swing
without the via-point, a lift on the estimated mass, none without the estimator).

lift-unknown-mass and lift-no-estimator follow Sec. 2.5.2 (geometric controller), the
others Sec. 2.6.3; tests/test_lift_sim_scenarios.py judges the Sec. 2.5 runs in detail.
"""

from __future__ import annotations

import pytest

from conftest import read_summary

# five full-length (21 s) runs in the module fixture: about 50 s on the project's 2-core VM
pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]
SCENARIOS = ("lift", "lift-no-switching", "lift-no-viapoint", "lift-unknown-mass", "lift-no-estimator")
SYSTEM_MASS = 0.531 + 0.178  # m_q + m_l, Sec. 2.6.2 / Table 4.4


@pytest.fixture(scope="module")
def runs(bundled_bus_run):
    out = {}
    for name in SCENARIOS:
        # `skyground run <name>` once per session: lift is shared with test_local_bus.py,
        # lift-unknown-mass and lift-no-estimator with test_lift_sim_scenarios.py
        folder, _ = bundled_bus_run(name)
        summary = read_summary(folder)
        assert summary["completed"] is True
        out[name] = (folder, summary["participants"]["lift"])
    return out


def test_lift_experiment_1_acceptance(runs):
    folder, s = runs["lift"]
    assert s["pull_after_start_s"] is not None and s["raise_after_start_s"] is not None
    assert 0.0 < s["pull_after_start_s"] < s["raise_after_start_s"]
    ex, ey, ez = s["final_load_error_m"]
    assert abs(ez) < 0.05 and abs(ex) < 0.1 and abs(ey) < 0.1   # Fig. 2.15(c)
    assert max(s["max_quad_pos_error_m"][:2]) < 0.05           # Fig. 2.15(a)
    assert s["lifted"] is True
    assert s["imu_missing"] == 0 and s["refused_commands"] == []
    for stem in ("lift.csv", "lift_z.png", "lift_errors.png", "lift_mass.png", "quad1.tlog"):
        assert (folder / stem).stat().st_size > 0


def test_no_switching_raises_later(runs):
    assert runs["lift-no-switching"][1]["raise_after_start_s"] > runs["lift"][1]["raise_after_start_s"] + 1.0


def test_no_switching_pulls_taut_when_lift_does_and_lags_in_z(runs):
    # Sec. 2.6.3: "Similarly as for the first experiment, the system jumps from Setup to Pull
    # approximately at 4.8 s": the blind m_l g feed-forward does not move the free quadrotor;
    # without the tension of (2.47) in Pull, the climb lags the reference (Fig. 2.16(a)).
    lift, nosw = runs["lift"][1], runs["lift-no-switching"][1]
    assert nosw["pull_after_start_s"] == pytest.approx(lift["pull_after_start_s"], abs=0.1)
    assert nosw["max_quad_pos_error_m"][2] > 5 * lift["max_quad_pos_error_m"][2]
    assert nosw["lifted"] is True


def test_no_viapoint_swings_more(runs):
    assert max(runs["lift-no-viapoint"][1]["max_load_swing_m"]) > 5 * max(runs["lift"][1]["max_load_swing_m"])


def test_unknown_mass_estimated_and_lifted(runs):
    # Sec. 2.5.2 set-up (geometric controller, r_pull held until the load leaves the ground)
    s = runs["lift-unknown-mass"][1]
    assert s["estimated_mass_kg"] == pytest.approx(SYSTEM_MASS, rel=0.05)
    assert s["lifted"] is True
    assert s["raise_after_start_s"] == pytest.approx(8.62, abs=0.4)


def test_no_estimator_does_not_lift(runs):
    s, unknown = runs["lift-no-estimator"][1], runs["lift-unknown-mass"][1]
    assert unknown["maneuver_duration_s"] <= s["maneuver_duration_s"]
    assert s["lifted"] is False
    # (2.33) with m~ = m_q in Raise: the pair sags m_l g / K_p,z = 1.746 / 4.779 = 0.37 m
    assert abs(s["final_load_error_m"][2]) > 0.2
    assert "estimated_mass_kg" not in s  # no estimate is used, none is reported
