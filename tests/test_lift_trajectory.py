"""Minimum-jerk lift trajectory (2.23)-(2.31) against closed forms and Sec. 2.6.3."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.lift.params import load_params
from mission.lift.trajectory import (
    LiftTrajectory,
    Segment,
    adjoint_final_conditions,
    evaluate,
    final_point,
    lift_trajectory,
    pull_point,
    retime_last_segment,
)

R_L0 = np.array([0.0, 0.0, 0.038])
R_Q0 = np.array([-0.5, 0.5, 0.5])


def exp1():
    return lift_trajectory(R_Q0, R_L0, 1.0, 1.0, (4.0, 8.0), rest=1.0)


def test_waypoints_from_load_and_cable():
    np.testing.assert_allclose(pull_point(R_L0, 1.0), [0.0, 0.0, 1.038])
    np.testing.assert_allclose(final_point(R_L0, 1.0, 1.0), [0.0, 0.0, 2.038])


def test_single_segment_is_10_15_6_polynomial():
    x0, xf, tf = np.array([-0.5, 0.5, 0.5]), np.array([0.0, 0.0, 2.038]), 12.0
    traj = LiftTrajectory((Segment(0.0, tf, x0, xf),))
    t = np.linspace(0.0, tf, 97, endpoint=False)  # jerk and snap jump to 0 at t_f (rest)
    s = (t / tf)[:, None]
    d = xf - x0
    ref = evaluate(traj, t)
    np.testing.assert_allclose(ref.position, x0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5), atol=1e-12)
    np.testing.assert_allclose(ref.velocity, d * (30 * s**2 - 60 * s**3 + 30 * s**4) / tf, atol=1e-12)
    np.testing.assert_allclose(ref.acceleration, d * (60 * s - 180 * s**2 + 120 * s**3) / tf**2, atol=1e-12)
    np.testing.assert_allclose(ref.jerk, d * (60 - 360 * s + 360 * s**2) / tf**3, atol=1e-12)
    np.testing.assert_allclose(ref.snap, d * (-360 + 720 * s) / tf**4, atol=1e-12)


def test_adjoint_final_conditions_closed_form():
    lam = adjoint_final_conditions(1.0, 3.0, 2.0)
    dx, tf = 2.0, 2.0
    np.testing.assert_allclose(lam, [-1440 * dx / tf**5, 720 * dx / tf**4, -120 * dx / tf**3])


def test_boundary_conditions_experiment_1():
    ref = evaluate(exp1(), [0.0, 4.0, 4.5, 5.0, 13.0, 20.0])
    np.testing.assert_allclose(ref.position[0], R_Q0)
    np.testing.assert_allclose(ref.position[1:4], np.tile([0.0, 0.0, 1.038], (3, 1)), atol=1e-12)
    np.testing.assert_allclose(ref.position[4:], np.tile([0.0, 0.0, 2.038], (2, 1)), atol=1e-12)
    np.testing.assert_allclose(ref.velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(ref.acceleration, 0.0, atol=1e-12)


@pytest.mark.parametrize("t_joint", [4.0, 5.0, 13.0])
def test_continuity_at_via_point_and_rest(t_joint):
    eps = 1e-7
    before, after = evaluate(exp1(), t_joint - eps), evaluate(exp1(), t_joint + eps)
    for a, b, tol in [(before.position, after.position, 1e-9), (before.velocity, after.velocity, 1e-7),
                      (before.acceleration, after.acceleration, 1e-5)]:
        np.testing.assert_allclose(a, b, atol=tol)


def test_cable_slack_until_pull_point():
    # Guard (2.10) must first hold exactly at r_pull, at the end of segment 1.
    t = np.linspace(0.0, 4.0, 401)
    dist = np.linalg.norm(evaluate(exp1(), t).position - R_L0, axis=1)
    assert np.all(dist[:-1] < 1.0)
    assert dist[-1] == pytest.approx(1.0, abs=1e-12)


def test_peak_speed_of_second_segment():
    t = np.linspace(5.0, 13.0, 801)
    vz = evaluate(exp1(), t).velocity[:, 2]
    assert vz.max() == pytest.approx(1.875 * 1.0 / 8.0, rel=1e-6)
    assert t[np.argmax(vz)] == pytest.approx(9.0)


def test_experiment_3_direct_segment_skips_pull_point():
    traj = lift_trajectory(R_Q0, R_L0, 1.0, 1.0, (12.0,))
    assert len(traj.segments) == 1 and traj.t_end == 12.0
    ref = evaluate(traj, 6.0)
    np.testing.assert_allclose(ref.position, (R_Q0 + np.array([0.0, 0.0, 2.038])) / 2, atol=1e-12)


def test_bad_initial_condition_rejected():
    with pytest.raises(ValueError):
        lift_trajectory([0.0, 0.0, 1.2], R_L0, 1.0, 1.0, (4.0, 8.0))
    with pytest.raises(ValueError):
        lift_trajectory(R_Q0, R_L0, 1.0, 1.0, (0.0, 8.0))


def test_retime_holds_pull_point_until_lift_off():
    traj = retime_last_segment(exp1(), 7.3)
    assert traj.segments[1].t_start == 7.3
    np.testing.assert_allclose(evaluate(traj, 7.0).position, [0.0, 0.0, 1.038])
    assert evaluate(traj, 7.4).velocity[2] > 0.0
    assert retime_last_segment(exp1(), 1.0).segments[1].t_start == 4.0


def test_minimum_jerk_beats_perturbed_profile():
    # Cost (2.25) grows under any admissible perturbation (zero value, slope, curvature at both ends).
    tf = 4.0
    traj = LiftTrajectory((Segment(0.0, tf, np.zeros(3), np.ones(3)),))
    n = 4000
    t = (np.arange(n) + 0.5) * tf / n
    jerk = evaluate(traj, t).jerk[:, 0]
    s = t / tf
    bump_jerk = np.gradient(np.gradient(np.gradient((s * (1 - s)) ** 3 * 0.2, t), t), t)
    cost = lambda j: float(np.sum(j**2) * tf / n)  # noqa: E731
    assert cost(jerk) < cost(jerk + bump_jerk)
    assert cost(jerk) == pytest.approx(720 / tf**5, rel=1e-4)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 13.0))
def test_velocity_is_derivative_of_position(t):
    h = 1e-5
    traj = exp1()
    fd = (evaluate(traj, t + h).position - evaluate(traj, t - h).position) / (2 * h)
    np.testing.assert_allclose(evaluate(traj, t).velocity, fd, atol=1e-6)


def test_bundled_experiments_build():
    p = load_params()
    assert set(p.experiments) >= {"exp1", "exp2", "exp3", "sim3d"}
    assert p.trajectory("exp1").t_end == pytest.approx(13.0)
    assert p.trajectory("exp3").t_end == pytest.approx(12.0)
    assert p.quad_mass == 0.531 and p.load_mass == 0.178
