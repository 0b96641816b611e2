"""Unicycle rover (3.3) and fixed nodes against closed forms."""

import numpy as np
import pytest

from vehicles import fixed_node as fn
from vehicles import rover as rv
from vehicles.params import load_rover_params

P = load_rover_params()


def run(state, a, w, seconds, params=P):
    cmd = rv.RoverCommand(np.asarray(a, float), np.asarray(w, float))
    for _ in range(round(seconds / 0.01)):
        state = rv.step(params, state, cmd, 0.01)
    return state


def test_straight_line_acceleration_closed_form():
    s = run(rv.initial_rover_state([[1.0, 2.0]], heading_rad=np.pi / 6), [0.1], [0.0], 2.0)
    d = 0.5 * 0.1 * 2.0 ** 2
    np.testing.assert_allclose(s.position[0, :2], [1 + d * np.cos(np.pi / 6), 2 + d * np.sin(np.pi / 6)],
                               atol=1e-12)
    assert s.speed_m_s[0] == pytest.approx(0.2, abs=1e-12)


def test_constant_turn_is_a_circle_of_radius_v_over_omega():
    v, w, t = 0.3, 0.8, 3.0
    s = run(rv.initial_rover_state([[0.0, 0.0]], speed_m_s=v), [0.0], [w], t)
    expected = [v / w * np.sin(w * t), v / w * (1 - np.cos(w * t))]
    np.testing.assert_allclose(s.position[0, :2], expected, atol=1e-10)
    assert s.heading_rad[0] == pytest.approx(w * t - 2 * np.pi * (w * t > np.pi), abs=1e-12)


def test_speed_and_turn_rate_limits():
    s = run(rv.initial_rover_state(np.zeros((2, 2))), [5.0, -5.0], [10.0, 0.0], 1.0)
    assert s.speed_m_s[0] == P.max_speed_m_s and s.speed_m_s[1] == P.min_speed_m_s
    assert s.heading_rad[0] == pytest.approx(P.max_turn_rate_rad_s - 2 * np.pi * (P.max_turn_rate_rad_s > np.pi))


def test_field_of_view_sector():
    s = rv.initial_rover_state([[0.0, 0.0]], heading_rad=np.pi / 2)
    pts = np.array([[0.0, 0.4, 0.0], [0.0, 0.6, 0.0], [0.4, 0.0, 0.0],
                    [0.4 * np.sin(0.5), 0.4 * np.cos(0.5), 0.0], [0.4 * np.sin(0.55), 0.4 * np.cos(0.55), 0]])
    np.testing.assert_array_equal(rv.in_field_of_view(P, s, pts), [[True, False, False, True, False]])


def test_footprint_is_octoroach_sized_rectangle():
    s = rv.initial_rover_state([[1.0, 1.0]], heading_rad=np.pi / 2)
    c = rv.footprint_corners(P, s)[0]
    np.testing.assert_allclose(c[0], [1.0 - P.width_m / 2, 1.0 + P.length_m / 2], atol=1e-12)
    assert np.linalg.norm(c[0] - c[1]) == pytest.approx(P.length_m)


def test_fixed_nodes_do_not_move():
    s = fn.initial_fixed_state([[-1.75, 1.75, 0.0], [3.0, -2.0, 0.0]])  # Sec. 3.1.3, Sec. 4.3.4
    out = fn.FixedNodeModel(fn.NodeKind.SENSOR).step(s, None, 0.01, np.random.default_rng(0))
    np.testing.assert_array_equal(out.position, s.position)
