"""bridge.geometry.angles and the heading of an attitude, against closed forms."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import geometry as g

finite = st.floats(-1e6, 1e6, allow_nan=False)
seeds = st.integers(0, 2**32 - 1)


def test_wrap_pi_known_angles():
    assert g.wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert g.wrap_pi(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    assert g.wrap_pi(7.0) == pytest.approx(7.0 - 2 * math.pi)
    assert g.wrap_pi(-math.pi) == math.pi     # the interval is (-pi, pi]
    assert g.wrap_pi(math.pi) == math.pi
    assert g.wrap_pi(2 * math.pi) == 0.0
    assert math.isnan(g.wrap_pi(math.inf)) and math.isnan(g.wrap_pi(math.nan))


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi, exclude_min=True))
def test_wrap_pi_leaves_an_angle_inside_the_interval_untouched(angle):
    # the modular form (a + pi) % (2 pi) - pi moves such angles by up to 2e-16 rad
    assert g.wrap_pi(angle) == angle
    assert g.wrap_pi(np.array([angle]))[0] == angle


@settings(max_examples=300, deadline=None)
@given(finite)
def test_wrap_pi_lands_in_the_interval_on_the_same_direction(angle):
    wrapped = g.wrap_pi(angle)
    assert -math.pi < wrapped <= math.pi
    turns = (angle - wrapped) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(seeds, st.integers(1, 40))
def test_wrap_pi_of_a_batch_is_bit_for_bit_the_wrap_of_each_angle(seed, n):
    rng = np.random.default_rng(seed)
    angles = rng.normal(size=(n, 2)) * rng.choice([1e-9, 1.0, 10.0, 1e5], size=(n, 1))
    angles[0, 0] = -math.pi
    batch = g.wrap_pi(angles)
    assert batch.shape == angles.shape
    assert batch.tolist() == [[g.wrap_pi(a) for a in row] for row in angles.tolist()]


def test_heading_of_vector_known_directions():
    assert g.heading_of_vector((1.0, 0.0)) == 0.0                     # east
    assert g.heading_of_vector([0.0, 2.0]) == pytest.approx(math.pi / 2)   # north
    assert g.heading_of_vector(np.array([-1.0, 0.0, 5.0])) == pytest.approx(math.pi)   # west; z ignored
    assert g.heading_of_vector((0.0, -3.0)) == pytest.approx(-math.pi / 2)  # south
    assert g.heading_of_vector((0.0, 0.0)) == 0.0
    batch = g.heading_of_vector(np.array([[[1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]]]))
    assert batch.shape == (1, 2)
    np.testing.assert_allclose(batch, [[math.pi / 4, -3 * math.pi / 4]])


def test_heading_of_vector_refuses_a_vector_without_x_and_y():
    with pytest.raises(ValueError, match=r"\(1,\)"):
        g.heading_of_vector(np.array([1.0]))


@settings(max_examples=100, deadline=None)
@given(seeds, st.integers(1, 30))
def test_heading_of_a_quaternion_is_that_of_the_body_x_axis(seed, n):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    x_axis = g.rotation_from_quaternion(q)[..., :, 0]
    np.testing.assert_allclose(g.heading_from_quaternion(q), np.arctan2(x_axis[:, 1], x_axis[:, 0]),
                               atol=1e-12)
    one = g.heading_from_quaternion(q[0])
    assert isinstance(one, float) and one == g.heading_of_vector(x_axis[0])


@settings(max_examples=200, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi))
def test_heading_is_the_z_y_x_yaw_and_for_a_level_body_the_2_48_yaw(roll, pitch, yaw):
    heading = g.heading_from_quaternion(g.quaternion_from_euler_zyx(roll, pitch, yaw))
    assert g.wrap_pi(heading - yaw) == pytest.approx(0.0, abs=1e-9)
    level = g.quaternion_from_euler_zxy(0.0, 0.0, yaw)
    assert g.heading_from_quaternion(level) == pytest.approx(g.euler_zxy_from_quaternion(level)[2], abs=1e-12)
