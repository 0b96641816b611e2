"""vehicles.frames: ENU<->NED, FLU<->FRD, quaternions, rotation matrices, Euler angles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicles import frames

angles = st.floats(-math.pi, math.pi, allow_nan=False)


def test_vectors_swap_axes_and_flip_z():
    np.testing.assert_array_equal(frames.enu_to_ned([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(frames.ned_to_enu([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(frames.flu_to_frd([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])


def test_enu_yaw_90_faces_north_which_is_ned_yaw_0():
    q_enu = frames.quat_from_euler(0.0, 0.0, math.pi / 2)  # nose to +y ENU = north
    q_ned = frames.quat_enu_flu_to_ned_frd(q_enu)
    np.testing.assert_allclose(q_ned, [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    nose_ned = frames.quat_to_rotmat(q_ned)[:, 0]
    np.testing.assert_allclose(nose_ned, [1.0, 0.0, 0.0], atol=1e-12)


def test_enu_identity_faces_east_which_is_ned_yaw_plus_90():
    roll, pitch, yaw = frames.euler_from_quat(frames.quat_enu_flu_to_ned_frd([1.0, 0, 0, 0]))
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert yaw == pytest.approx(math.pi / 2)


def test_nose_down_flu_pitch_is_negative_frd_pitch():
    q_enu = frames.quat_from_euler(0.0, 0.2, 0.0)  # FLU: +pitch tips the nose down
    nose = frames.quat_to_rotmat(q_enu)[:, 0]
    assert nose[2] < 0.0
    _, pitch_frd, _ = frames.euler_from_quat(frames.quat_enu_flu_to_ned_frd(q_enu))
    assert pitch_frd == pytest.approx(-0.2)


@settings(max_examples=300, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles)
def test_quaternion_round_trip_and_euler_mapping(roll, pitch, yaw):
    q = frames.quat_from_euler(roll, pitch, yaw)
    q_ned = frames.quat_enu_flu_to_ned_frd(q)
    back = frames.quat_ned_frd_to_enu_flu(q_ned)
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-12  # q and -q: same rotation
    expected = frames.euler_flu_to_frd(roll, pitch, yaw)
    got = frames.euler_from_quat(q_ned)
    # roll and yaw are angles: -pi and +pi are the same roll
    assert frames.wrap_pi(got[0] - expected[0]) == pytest.approx(0.0, abs=1e-9)
    assert got[1] == pytest.approx(expected[1], abs=1e-9)
    assert frames.wrap_pi(got[2] - expected[2]) == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles,
       st.lists(st.floats(-10, 10), min_size=3, max_size=3))
def test_rotmat_and_quaternion_conversions_agree_on_vectors(roll, pitch, yaw, v_body):
    q = frames.quat_from_euler(roll, pitch, yaw)
    r_ned = frames.rotmat_enu_flu_to_ned_frd(frames.quat_to_rotmat(q))
    np.testing.assert_allclose(r_ned, frames.quat_to_rotmat(frames.quat_enu_flu_to_ned_frd(q)),
                               atol=1e-12)
    # the same physical vector, expressed either way, must agree
    v_world_enu = frames.quat_to_rotmat(q) @ np.array(v_body)
    np.testing.assert_allclose(r_ned @ frames.flu_to_frd(v_body), frames.enu_to_ned(v_world_enu),
                               atol=1e-9)
    np.testing.assert_allclose(frames.rotmat_ned_frd_to_enu_flu(r_ned), frames.quat_to_rotmat(q),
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
    q = frames.quat_from_euler_zxy(roll, pitch, yaw)
    np.testing.assert_allclose(frames.quat_to_rotmat(q), r, atol=1e-12)
    got = frames.euler_zxy_from_quat(q)
    np.testing.assert_allclose(got[:2], (roll, pitch), atol=1e-9)
    assert frames.wrap_pi(got[2] - yaw) == pytest.approx(0.0, abs=1e-9)


def test_yaw_conversion_known_headings():
    assert frames.yaw_enu_to_ned(0.0) == pytest.approx(math.pi / 2)      # east
    assert frames.yaw_enu_to_ned(math.pi / 2) == pytest.approx(0.0)      # north
    assert frames.yaw_enu_to_ned(math.pi) == pytest.approx(-math.pi / 2)  # west
    assert frames.yaw_ned_to_enu(frames.yaw_enu_to_ned(0.7)) == pytest.approx(0.7)
