"""Trajectory evaluation at one time and at many (memoised coefficients), and estimator pieces."""

import numpy as np

from mission.lift.params import load_params
from mission.lift.trajectory import LiftTrajectory, Segment, evaluate, segment_coefficients

FIELDS = ("position", "velocity", "acceleration", "jerk", "snap")


def test_scalar_time_gives_the_row_of_the_vector_evaluation():
    params = load_params()
    for name in params.experiments:
        traj = params.trajectory(name, 0.5)
        joints = [t for seg in traj.segments for t in (seg.t_start, seg.t_start + seg.duration)]
        ts = np.concatenate((np.linspace(-1.0, traj.t_end + 1.0, 701), joints))
        vec = evaluate(traj, ts)
        for i, t in enumerate(ts):
            ref = evaluate(traj, float(t))
            for f in FIELDS:
                assert getattr(ref, f).shape == (3,)
                np.testing.assert_array_equal(getattr(ref, f), getattr(vec, f)[i],
                                              err_msg=f"{name} t={t} {f}")


def test_scalar_evaluation_holds_end_points_and_hits_closed_form_midpoint():
    seg = Segment(1.0, 2.0, np.array([0.0, 0.0, 0.5]), np.array([1.0, -2.0, 1.5]))
    traj = LiftTrajectory((seg,))
    before, after, mid = evaluate(traj, 0.0), evaluate(traj, 4.0), evaluate(traj, 2.0)
    np.testing.assert_array_equal(before.position, seg.p_start)
    np.testing.assert_array_equal(after.position, seg.p_end)
    assert not before.velocity.any() and not after.acceleration.any()
    # rest-to-rest minimum jerk: midpoint halfway, peak speed 15/8 * distance / t_f
    np.testing.assert_allclose(mid.position, 0.5 * (seg.p_start + seg.p_end), atol=1e-12)
    np.testing.assert_allclose(mid.velocity, 15.0 / 8.0 * (seg.p_end - seg.p_start) / 2.0, atol=1e-12)


def test_memoised_coefficients_cannot_be_modified_by_a_caller():
    seg = Segment(0.0, 1.0, np.zeros(3), np.ones(3))
    c = segment_coefficients(seg)
    assert not c.flags.writeable
    # unit rest-to-rest segment: 10 t^3 - 15 t^4 + 6 t^5
    np.testing.assert_allclose(c[3:], [[10.0] * 3, [-15.0] * 3, [6.0] * 3], atol=1e-12)


def test_forgetting_rate_is_the_closed_form_of_2_45_with_the_spectral_norm():
    from mission.lift.estimator import forgetting_rate
    est = load_params().estimator
    rng = np.random.default_rng(5)
    for _ in range(200):
        a = rng.standard_normal((4, 4))
        p = a @ a.T * rng.uniform(0.01, 2.0 * est.k_0 / 4.0)
        expected = max(0.0, est.gamma_0 * (1.0 - float(np.linalg.norm(p, 2)) / est.k_0))
        assert forgetting_rate(p, est) == expected
    # diagonal P: ||P|| is its largest entry, gamma vanishes at ||P|| >= k_0
    assert forgetting_rate(np.diag([0.5 * est.k_0, 0.1, 0.1, 0.1]), est) == 0.5 * est.gamma_0
    assert forgetting_rate(np.diag([2.0 * est.k_0, 0.1, 0.1, 0.1]), est) == 0.0


def test_regressor_is_f_z_b_and_identity_of_2_42():
    from mission.lift.estimator import regressor
    from bridge.geometry import rotation_from_euler_zxy
    r = rotation_from_euler_zxy(np.array([0.2]), np.array([-0.1]), np.array([1.0]))[0]
    w = regressor(6.5, r)
    np.testing.assert_array_equal(w, np.column_stack([6.5 * r[:, 2], np.eye(3)]))
