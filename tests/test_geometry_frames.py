"""bridge.geometry.frames: world ENU <-> NED and body FLU <-> FRD for vectors, attitudes and angles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import geometry as g

angles = st.floats(-math.pi, math.pi, allow_nan=False)


def test_vectors_swap_axes_and_flip_z():
    np.testing.assert_array_equal(g.enu_to_ned([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(g.ned_to_enu([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(g.flu_to_frd([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])


def test_enu_yaw_90_faces_north_which_is_ned_yaw_0():
    q_enu = g.quaternion_from_euler_zyx(0.0, 0.0, math.pi / 2)  # nose to +y ENU = north
    q_ned = g.quaternion_enu_flu_to_ned_frd(q_enu)
    np.testing.assert_allclose(q_ned, [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    nose_ned = g.rotation_from_quaternion(q_ned)[:, 0]
    np.testing.assert_allclose(nose_ned, [1.0, 0.0, 0.0], atol=1e-12)


def test_enu_identity_faces_east_which_is_ned_yaw_plus_90():
    roll, pitch, yaw = g.euler_zyx_from_quaternion(g.quaternion_enu_flu_to_ned_frd([1.0, 0, 0, 0]))
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert yaw == pytest.approx(math.pi / 2)


def test_nose_down_flu_pitch_is_negative_frd_pitch():
    q_enu = g.quaternion_from_euler_zyx(0.0, 0.2, 0.0)  # FLU: +pitch tips the nose down
    nose = g.rotation_from_quaternion(q_enu)[:, 0]
    assert nose[2] < 0.0
    _, pitch_frd, _ = g.euler_zyx_from_quaternion(g.quaternion_enu_flu_to_ned_frd(q_enu))
    assert pitch_frd == pytest.approx(-0.2)


@settings(max_examples=300, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles)
def test_quaternion_round_trip_and_euler_mapping(roll, pitch, yaw):
    q = g.quaternion_from_euler_zyx(roll, pitch, yaw)
    q_ned = g.quaternion_enu_flu_to_ned_frd(q)
    back = g.quaternion_ned_frd_to_enu_flu(q_ned)
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-12  # q and -q: same rotation
    expected = g.euler_zyx_flu_to_frd(roll, pitch, yaw)
    got = g.euler_zyx_from_quaternion(q_ned)
    # roll and yaw are angles: -pi and +pi are the same roll
    assert g.wrap_pi(got[0] - expected[0]) == pytest.approx(0.0, abs=1e-9)
    assert got[1] == pytest.approx(expected[1], abs=1e-9)
    assert g.wrap_pi(got[2] - expected[2]) == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles,
       st.lists(st.floats(-10, 10), min_size=3, max_size=3))
def test_rotation_and_quaternion_conversions_agree_on_vectors(roll, pitch, yaw, v_body):
    q = g.quaternion_from_euler_zyx(roll, pitch, yaw)
    r_ned = g.rotation_enu_flu_to_ned_frd(g.rotation_from_quaternion(q))
    np.testing.assert_allclose(r_ned, g.rotation_from_quaternion(g.quaternion_enu_flu_to_ned_frd(q)),
                               atol=1e-12)
    # the same physical vector, expressed either way, must agree
    v_world_enu = g.rotation_from_quaternion(q) @ np.array(v_body)
    np.testing.assert_allclose(r_ned @ g.flu_to_frd(v_body), g.enu_to_ned(v_world_enu),
                               atol=1e-9)
    np.testing.assert_allclose(g.rotation_ned_frd_to_enu_flu(r_ned), g.rotation_from_quaternion(q),
                               atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.4, 1.4), st.floats(-1.5, 1.5), angles)
def test_zxy_sequence_matches_dissertation_matrix_2_48(roll, pitch, yaw):
    c, s = math.cos, math.sin
    f, t, p = roll, pitch, yaw
    r = np.array([
        [c(p) * c(t) - s(f) * s(p) * s(t), -c(f) * s(p), c(p) * s(t) + c(t) * s(f) * s(p)],
        [c(t) * s(p) + c(p) * s(f) * s(t), c(f) * c(p), s(p) * s(t) - c(p) * c(t) * s(f)],
        [-c(f) * s(t), s(f), c(f) * c(t)]])
    q = g.quaternion_from_euler_zxy(roll, pitch, yaw)
    np.testing.assert_allclose(g.rotation_from_quaternion(q), r, atol=1e-12)
    got = g.euler_zxy_from_quaternion(q)
    np.testing.assert_allclose(got[:2], (roll, pitch), atol=1e-9)
    assert g.wrap_pi(got[2] - yaw) == pytest.approx(0.0, abs=1e-9)


def test_yaw_conversion_known_headings():
    assert g.yaw_enu_to_ned(0.0) == pytest.approx(math.pi / 2)      # east
    assert g.yaw_enu_to_ned(math.pi / 2) == pytest.approx(0.0)      # north
    assert g.yaw_enu_to_ned(math.pi) == pytest.approx(-math.pi / 2)  # west
    assert g.yaw_ned_to_enu(g.yaw_enu_to_ned(0.7)) == pytest.approx(0.7)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_batches_convert_row_by_row_and_each_permutation_is_an_involution(seed, n):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 2, 3)) * 100.0
    ned = g.enu_to_ned(v)
    assert ned.shape == v.shape
    np.testing.assert_array_equal(ned, v @ g.T_ENU_NED.T)
    np.testing.assert_array_equal(g.ned_to_enu(ned), v)
    np.testing.assert_array_equal(g.frd_to_flu(g.flu_to_frd(v)), v)
    np.testing.assert_array_equal(ned[-1, 1], g.enu_to_ned(v[-1, 1]))
    q = g.quaternion_normalize(rng.normal(size=(n, 4)))
    q_ned = g.quaternion_enu_flu_to_ned_frd(q)
    np.testing.assert_allclose(g.quaternion_ned_frd_to_enu_flu(q_ned), q, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(q_ned[0], g.quaternion_enu_flu_to_ned_frd(q[0]))
    r = g.rotation_from_quaternion(q)
    np.testing.assert_allclose(g.rotation_enu_flu_to_ned_frd(r), g.rotation_from_quaternion(q_ned),
                               rtol=0, atol=1e-14)  # a few rounding steps of sqrt(1/2) apart


def test_frame_permutations_are_proper_rotations():
    for t in (g.T_ENU_NED, g.T_FLU_FRD):
        np.testing.assert_array_equal(t @ t, np.eye(3))
        assert np.linalg.det(t) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="3 components"):
        g.enu_to_ned([1.0, 2.0])
