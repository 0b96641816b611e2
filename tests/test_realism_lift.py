"""Experiment 1 with the lab profile looks like the experiment of Sec. 2.6.3, not like an
ideal simulation: tracking errors like the dissertation's and well above the ideal run's, the
load lifted within bounds (the 20-seed distributions are in docs/lift.md)."""

from __future__ import annotations

import pytest

from conftest import read_summary, run_cli

# two full-length (21 s) in-process runs, about 15 s; the lab one is the bundled lift
# (realism = "lab") shared with other modules, the test below checks it is lab
pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]
SYSTEM_MASS = 0.531 + 0.178  # m_q + m_l, Sec. 2.6.2


@pytest.fixture(scope="module")
def lift(tmp_path_factory, lift_in_process_run):
    out = {"lab": read_summary(lift_in_process_run[0])["participants"]}
    folder = tmp_path_factory.mktemp("ideal") / "run"
    result = run_cli("run", "lift", "--in-process", "--no-progress", "--out", str(folder),
                     "--set", "quad1.realism=ideal", timeout=240.0)
    assert result.returncode == 0, result.stderr
    out["ideal"] = read_summary(folder)["participants"]
    return out


def test_lab_tracking_errors_are_the_dissertation_s_and_well_above_ideal(lift):
    lab, ideal = lift["lab"]["lift"], lift["ideal"]["lift"]
    ex, ey, ez = lab["max_quad_pos_error_m"]
    assert 0.01 <= ex <= 0.05 and 0.01 <= ey <= 0.05 and ez < 0.03   # Fig. 2.15(a)
    assert min(ex, ey) >= 2 * max(ideal["max_quad_pos_error_m"][:2])
    assert max(lab["max_quad_vel_error_mps"][:2]) > 2 * max(ideal["max_quad_vel_error_mps"][:2])


def test_lab_lifts_the_load_within_bounds_with_setup_pull_chatter(lift):
    lab, ideal = lift["lab"]["lift"], lift["ideal"]["lift"]
    assert lab["lifted"] is True
    fx, fy, fz = lab["final_load_error_m"]
    assert abs(fz) < 0.05 and abs(fx) < 0.1 and abs(fy) < 0.1          # Fig. 2.15(c)
    assert lab["mode_switches"] >= 2 * ideal["mode_switches"]           # Fig. 2.14(b)
    # the estimate is of noisy data now: close, but not exact as on ideal
    assert lab["estimated_mass_kg"] == pytest.approx(SYSTEM_MASS, rel=0.05)
    assert abs(lab["estimated_mass_kg"] - SYSTEM_MASS) > 10 * abs(ideal["estimated_mass_kg"] - SYSTEM_MASS)


def test_the_physics_reports_its_own_load_transitions_beside_the_guards(lift):
    for realism in ("lab", "ideal"):
        parts = lift[realism]
        physics = parts["quad1"]["vehicles"]["quad1"]["load_transitions"]
        guards = parts["lift"]
        assert parts["quad1"]["vehicles"]["quad1"]["realism"] == realism
        # the mission's Setup -> Pull guard fires before the cable is taut (it is 1 cm
        # early, by design); the load leaves the ground after it
        assert physics["first_s"]["raise"] > guards["t_pull_s"]  # both sim time
        assert physics["count"] == len(physics["changes"]) >= 1
        assert physics["changes"][0]["from"] == "SETUP"
