"""bridge.geometry.rotations: quaternions, rotation matrices and Euler angles against closed forms."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import geometry as g

angles = st.floats(-math.pi, math.pi, allow_nan=False)
seeds = st.integers(0, 2**32 - 1)


def _rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def _random_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    q[::3, rng.integers(4)] *= 1e-9  # near the branch changes of Shepperd's method
    return q


@settings(max_examples=100, deadline=None)
@given(seeds, st.integers(1, 30))
def test_rotation_of_a_quaternion_is_orthonormal_and_proper(seed, n):
    r = g.rotation_from_quaternion(_random_quaternions(np.random.default_rng(seed), n) * 7.0)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape),
                               rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, rtol=0, atol=1e-14)


@settings(max_examples=100, deadline=None)
@given(seeds, st.integers(1, 30))
def test_quaternion_rotation_quaternion_round_trip(seed, n):
    q = _random_quaternions(np.random.default_rng(seed), n)
    unit = g.quaternion_normalize(q)
    assert np.all(unit[:, 0] >= 0.0)                       # q and -q: the one with w >= 0
    np.testing.assert_allclose(np.linalg.norm(unit, axis=-1), 1.0, rtol=0, atol=1e-15)
    back = g.quaternion_from_rotation(g.rotation_from_quaternion(q))
    np.testing.assert_allclose(back, unit, rtol=0, atol=1e-14)


@settings(max_examples=100, deadline=None)
@given(seeds)
def test_quaternion_product_composes_rotations_and_rotates_vectors(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(2, 5, 4))
    r_ab = g.rotation_from_quaternion(g.quaternion_multiply(a, b))
    np.testing.assert_allclose(r_ab, g.rotation_from_quaternion(a) @ g.rotation_from_quaternion(b),
                               rtol=0, atol=1e-14)
    # v_world = q v_body q^-1 equals R v_body
    v = rng.normal(size=(5, 3))
    qa = g.quaternion_normalize(a)
    v_q = np.concatenate([np.zeros((5, 1)), v], axis=1)
    conj = qa * np.array([1.0, -1.0, -1.0, -1.0])
    rotated = g.quaternion_multiply(g.quaternion_multiply(qa, v_q), conj)
    np.testing.assert_allclose(rotated[:, 1:], np.einsum("nij,nj->ni", g.rotation_from_quaternion(a), v),
                               rtol=0, atol=1e-13)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-3.1, 3.1), angles)
def test_zxy_angles_build_rz_rx_ry_of_2_48_and_come_back(roll, pitch, yaw):
    r = g.rotation_from_euler_zxy(roll, pitch, yaw)
    np.testing.assert_allclose(r, _rz(yaw) @ _rx(roll) @ _ry(pitch), rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.rotation_from_quaternion(g.quaternion_from_euler_zxy(roll, pitch, yaw)),
                               r, rtol=0, atol=1e-14)
    got = g.euler_zxy_from_rotation(r)
    assert all(isinstance(a, float) for a in got)          # one matrix: plain floats
    np.testing.assert_allclose(got[:2], (roll, pitch), rtol=0, atol=1e-9)
    assert g.wrap_pi(got[2] - yaw) == pytest.approx(0.0, abs=1e-9)
    assert g.euler_zxy_from_quaternion(g.quaternion_from_rotation(r)) == pytest.approx(got, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles)
def test_zyx_angles_build_rz_ry_rx_and_come_back(roll, pitch, yaw):
    q = g.quaternion_from_euler_zyx(roll, pitch, yaw)
    np.testing.assert_allclose(g.rotation_from_quaternion(q), _rz(yaw) @ _ry(pitch) @ _rx(roll),
                               rtol=0, atol=1e-14)
    got = g.euler_zyx_from_quaternion(q)
    assert g.wrap_pi(got[0] - roll) == pytest.approx(0.0, abs=1e-9)
    assert got[1] == pytest.approx(pitch, abs=1e-9)
    assert g.wrap_pi(got[2] - yaw) == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=50, deadline=None)
@given(seeds, st.integers(2, 12))
def test_one_body_converts_exactly_as_inside_a_batch(seed, n):
    """Floats for one body and arrays for a batch run one formula: the same bits."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    roll, pitch, yaw = rng.uniform(-3, 3, (3, n))
    r = g.rotation_from_quaternion(q)
    batch_zxy = g.euler_zxy_from_rotation(r)
    batch_zyx = g.euler_zyx_from_quaternion(q)
    batch_q_zxy = g.quaternion_from_euler_zxy(roll, pitch, yaw)
    batch_q_zyx = g.quaternion_from_euler_zyx(roll, pitch, yaw)
    batch_r = g.rotation_from_euler_zxy(roll, pitch, yaw)
    for i in range(n):
        np.testing.assert_array_equal(g.rotation_from_quaternion(q[i]), r[i])
        assert g.euler_zxy_from_rotation(r[i]) == tuple(a[i] for a in batch_zxy)
        assert g.euler_zxy_from_quaternion(q[i]) == tuple(a[i] for a in batch_zxy)
        assert g.euler_zyx_from_quaternion(q[i]) == tuple(a[i] for a in batch_zyx)
        np.testing.assert_array_equal(g.quaternion_from_euler_zxy(roll[i], pitch[i], yaw[i]), batch_q_zxy[i])
        np.testing.assert_array_equal(g.quaternion_from_euler_zyx(roll[i], pitch[i], yaw[i]), batch_q_zyx[i])
        np.testing.assert_array_equal(g.rotation_from_euler_zxy(roll[i], pitch[i], yaw[i]), batch_r[i])
    np.testing.assert_array_equal(g.quaternion_from_rotation(r[0]), g.quaternion_from_rotation(r)[0])


@settings(max_examples=100, deadline=None)
@given(seeds)
def test_level_rotation_keeps_the_heading_and_nothing_else(seed):
    rng = np.random.default_rng(seed)
    roll, pitch, yaw = rng.uniform(-1.2, 1.2, 6), rng.uniform(-1.2, 1.2, 6), rng.uniform(-3, 3, 6)
    level = g.level_rotation(g.rotation_from_euler_zxy(roll, pitch, yaw))
    np.testing.assert_allclose(level, np.stack([_rz(a) for a in yaw]), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(g.rotation_from_yaw(yaw), g.rotation_from_euler_zxy(0 * yaw, 0 * yaw, yaw))


def test_known_attitudes():
    # yaw +90 deg in ENU/FLU: the nose (body x) points along world +y (north)
    np.testing.assert_allclose(g.rotation_from_yaw(math.pi / 2)[:, 0], [0.0, 1.0, 0.0], atol=1e-15)
    # (2.48): positive pitch about body y tilts body x toward -z... and body z toward +x
    r = g.rotation_from_euler_zxy(0.0, 0.3, 0.0)
    assert r[0, 2] == pytest.approx(math.sin(0.3)) and r[2, 0] == pytest.approx(-math.sin(0.3))
    np.testing.assert_array_equal(g.quaternion_normalize([-2.0, 0.0, 0.0, 0.0]), [1.0, 0.0, 0.0, 0.0])
    assert g.wrap_pi(-math.pi) == math.pi and g.wrap_pi(3 * math.pi) == math.pi


def test_wrong_shapes_are_refused_with_the_shape():
    with pytest.raises(ValueError, match=r"4 components.*\(3,\)"):
        g.rotation_from_quaternion([1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"\(3, 3\).*\(2, 3\)"):
        g.quaternion_from_rotation(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        g.euler_zxy_from_rotation(np.eye(4))
