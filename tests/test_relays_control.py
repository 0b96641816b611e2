"""Pure functions of the relays mission: obstacle distance, Algorithm 3.1, (3.5)-(3.14),
the next-target rule, the relay's dynamic inversion."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.relays.obstacles import ConvexObstacle, TargetRegion, load_world, world_names
from mission.relays.potential import (
    RelayGains, SensorGains, TargetSchedule, relay_command, relay_gradient, scaling_factors,
    sensor_command, sensor_terms,
)
from mission.kit.minimum_jerk import minimum_jerk

SQUARE = ConvexObstacle.make("sq", [[1, 1], [-1, 1], [-1, -1], [1, -1]])
BETA = (0.295, 0.125, 0.105)


def test_distance_is_to_the_polygon_not_its_centre():
    assert SQUARE.distance([3.0, 0.0]) == pytest.approx(2.0)          # face
    assert SQUARE.distance([2.0, 2.0]) == pytest.approx(math.sqrt(2))  # corner
    assert SQUARE.distance([0.5, 0.2]) == 0.0                          # inside
    assert SQUARE.closest_point([0.5, 0.2])[1] == pytest.approx(-0.5)  # depth to the nearest edge
    np.testing.assert_allclose(SQUARE.away([3.0, 0.0]), [1.0, 0.0])
    np.testing.assert_allclose(SQUARE.away([0.9, 0.0]), [1.0, 0.0])    # inside: out the nearest edge


def test_vertex_order_does_not_matter_and_non_convex_is_refused():
    shuffled = ConvexObstacle.make("t", [[0, 0], [0, 1], [1, 0]])
    assert shuffled.distance([1.0, 1.0]) == pytest.approx(math.sqrt(0.5))
    with pytest.raises(ValueError):
        ConvexObstacle.make("c", [[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]])


@settings(max_examples=60, deadline=None)
@given(st.floats(-4, 4), st.floats(-4, 4))
def test_vectorised_distance_equals_the_scalar_one(x, y):
    tri = ConvexObstacle.make("t", [[0.25, -1.2], [0.85, -1.05], [0.55, -0.55]])
    assert tri.signed_distances([[x, y]])[0] == pytest.approx(tri.closest_point([x, y])[1], abs=1e-12)


def test_algorithm_3_1_gives_the_largest_weight_to_the_largest_error():
    assert scaling_factors(3.0, 0.2, 0.1, BETA) == (0.295, 0.125, 0.105)   # lines 4-7
    assert scaling_factors(3.0, 0.1, 0.2, BETA) == (0.295, 0.105, 0.125)   # line 9
    assert scaling_factors(0.1, 0.3, 0.0, BETA) == (0.125, 0.295, 0.105)   # line 11
    assert scaling_factors(0.1, 0.0, 0.3, BETA) == (0.125, 0.105, 0.295)   # line 13
    assert scaling_factors(0.0, 0.3, 0.2, BETA) == (0.105, 0.295, 0.125)   # line 17
    assert scaling_factors(0.0, 0.2, 0.3, BETA) == (0.105, 0.125, 0.295)   # line 19


def test_target_attraction_is_3_6_gradient():
    g = SensorGains()
    target = TargetRegion("t", np.array([2.0, 0.0]))
    terms = sensor_terms([0.0, 0.0], [], target, [], g)
    # only U_t active, e_t largest: eta_t = beta_1, grad = eta_t (q - phi_tau)
    assert terms.eta[0] == 0.295
    np.testing.assert_allclose(terms.gradient, [-0.59, 0.0])
    inside = sensor_terms([1.8, 0.0], [], target, [], g)  # within d_osens: U_t = 0
    np.testing.assert_allclose(inside.gradient, [0.0, 0.0])


def test_inter_sensor_terms_attract_beyond_half_delta_r_and_repel_inside_d_ocol():
    g = SensorGains()
    far = sensor_terms([0.0, 0.0], [[0.8, 0.0]], None, [], g)
    assert far.gradient[0] < 0.0  # descending the gradient moves toward the other sensor
    np.testing.assert_allclose(far.gradient, [-far.eta[1] * 0.8, 0.0])
    band = sensor_terms([0.0, 0.0], [[0.45, 0.0]], None, [], g)  # d_ocol < gap, rho <= delta_r / 2
    np.testing.assert_allclose(band.gradient, [0.0, 0.0])
    close = sensor_terms([0.0, 0.0], [[0.3, 0.0]], None, [], g)
    gap, eta = 0.3 - 2 * g.footprint_radius_m, close.eta[1]  # (3.8) between the footprints
    expected = eta * (1 / gap - 1 / g.d_ocol) / gap**2  # -d/drho of (3.8), along -x
    np.testing.assert_allclose(close.gradient, [expected, 0.0])


def test_inter_sensor_barrier_is_at_contact_of_the_footprints():
    g = SensorGains()
    contact = 2 * g.footprint_radius_m
    near = sensor_terms([0.0, 0.0], [[contact + 0.005, 0.0]], None, [], g)
    nearer = sensor_terms([0.0, 0.0], [[contact + 0.002, 0.0]], None, [], g)
    assert near.gradient[0] > 0.0 and nearer.gradient[0] > 4 * near.gradient[0]  # ~1/gap^3
    assert sensor_terms([0.0, 0.0], [[contact + 0.005, 0.0]], None, [], g).errors[1] > 0.25


def test_d_ocol_must_leave_room_for_the_footprints_below_half_delta_r():
    with pytest.raises(ValueError, match="footprint"):
        SensorGains(d_ocol=0.4)  # 0.4 + 2 x 0.0716 > 0.5


def test_obstacle_repulsion_uses_the_polygon_distance_from_the_footprint():
    g = SensorGains()
    q = [1.0 + g.footprint_radius_m + 0.1, 0.3]  # 0.1 m from the square's east face
    terms = sensor_terms(q, [], None, [SQUARE], g)
    rho, eta = 0.1, terms.eta[2]
    np.testing.assert_allclose(terms.gradient, [-eta * (1 / rho - 1 / g.d_obj) / rho**2, 0.0], atol=1e-9)
    assert terms.eta[2] == 0.295  # e_o is the only error
    out = sensor_terms([1.0 + g.footprint_radius_m + g.d_obj + 0.01, 0.3], [], None, [SQUARE], g)
    np.testing.assert_allclose(out.gradient, [0.0, 0.0])


def test_3_11_turns_toward_the_force_and_damps_speed():
    g = SensorGains()
    # force -grad U points +y; a sensor heading east turns left (omega > 0)
    a, w = sensor_command([0.0, -1.0], 0.0, 0.0, g)
    assert a == pytest.approx(0.0, abs=1e-12) and w == pytest.approx(g.k1 * math.pi / 2)
    # heading along the force: accelerate by |F| minus k0 v
    a, w = sensor_command([0.0, -1.0], 0.2, math.pi / 2, g)
    assert a == pytest.approx(1.0 - g.k0 * 0.2) and w == pytest.approx(0.0)
    # force behind-right (south-west of a robot facing north-east) turns the short way
    _, w = sensor_command([1.0, 0.9], 0.0, 3.0, g)
    assert abs(w) <= g.k1 * math.pi


def test_relay_3_12_to_3_14_attracts_to_far_sensors_and_damps():
    gains = RelayGains()
    sensors = [[1.0, 0.0, 0.0], [0.3, 0.0, 0.0]]  # only the first is beyond delta_r / 2
    np.testing.assert_allclose(relay_gradient([0, 0, 1], sensors, gains), [-0.425, 0.0])
    u = relay_command([0, 0, 1], [0.0, 0.2, 0.0], sensors, gains)
    np.testing.assert_allclose(u, [0.95 * 0.425, -0.85 * 0.2])  # -k3 grad U_r - k4 q_r'


def test_relay_law_keeps_up_with_a_slow_sensor_with_the_damping_sign():
    """Double integrator (3.4) under (3.14): with -k4 q' the relay follows a sensor moving
    at 0.1 m/s and stays within delta_r; with the printed +k4 q' it runs away."""
    gains, dt = RelayGains(), 0.01

    def worst(sign: float) -> float:
        q, v, far = np.zeros(2), np.zeros(2), 0.0
        for k in range(3000):
            s = np.array([0.1 * k * dt, 0.0])
            u = -gains.k3 * relay_gradient(q, [s], gains) + sign * gains.k4 * v
            v = v + u * dt
            q = q + v * dt
            far = max(far, float(np.linalg.norm(q - s)))
        return far

    assert worst(-1.0) < gains.delta_r
    assert worst(+1.0) > 10.0


def test_schedule_moves_on_when_any_sensor_senses_the_target():
    t1, t2 = TargetRegion("a", np.array([1.0, 0.0])), TargetRegion("b", np.array([0.0, 1.0]))
    s = TargetSchedule((t1, t2), d_osens=0.4)
    assert s.update(0, [[0.0, 0.0], [0.5, 0.0]]) is t1
    assert s.update(10, [[0.0, 0.0], [0.7, 0.0]]) is t2 and s.sensed_us == [10]
    assert s.update(20, [[0.0, 0.8]]) is None and s.sensed_us == [10, 20]


def test_minimum_jerk_climb_ends_at_rest_at_the_height():
    assert minimum_jerk(0.0, 1.0, 3.0, 0.0) == (0.0, 0.0, 0.0)
    z, v, a = minimum_jerk(0.0, 1.0, 3.0, 3.0)
    assert z == pytest.approx(1.0) and v == pytest.approx(0.0) and a == pytest.approx(0.0)
    assert minimum_jerk(0.0, 1.0, 3.0, 1.5)[1] == pytest.approx(1.875 / 3.0)


def test_bundled_world_fig_3_3_is_the_sec_3_1_3_set_up():
    assert "fig_3_3" in world_names()
    w = load_world("fig_3_3")
    assert w.workspace == (-2.0, 2.0, -2.0, 2.0, 1.5)
    np.testing.assert_allclose(w.base, [-1.75, 1.75])
    assert len(w.obstacles) == 4 and len(w.targets) == 2
    for t in w.targets:  # targets and obstacles do not overlap (O and T disjoint, Sec. 3.1.1)
        assert min(o.distance(t.centre) for o in w.obstacles) > t.radius_m


def test_a_sensor_keeps_moving_inside_its_target_region():
    """Sec. 3.2.5: once there it "continues moving around within the region" (point robot, (3.25) field)."""
    from mission.relays.potential import RegionRoam, SensorGains, sensor_terms

    region = TargetRegion("tau", np.array([1.0, -0.5]), 0.2)
    gains = SensorGains(d_osens=0.1, d_ocol=0.2, d_obj=0.3, fixed_eta=(0.6, 0.4, 0.4))
    roam = RegionRoam(region, gains.d_osens, np.random.default_rng(3))
    q, dt, speed = np.array([0.0, 0.0]), 0.05, 0.15  # m, s, m/s: the rovers' pace
    inside, path = [], 0.0
    for k in range(int(60.0 / dt)):
        aim = roam.update(round(k * dt * 1e6), q)
        assert math.hypot(*(aim.centre - region.centre)) <= region.radius_m + 1e-12
        grad = sensor_terms(q, [], aim, [], gains).gradient
        step = -grad / max(np.linalg.norm(grad), 1e-9) * speed * dt if np.linalg.norm(grad) > 0 else 0.0
        q = q + step
        if roam.reached_us is not None:
            inside.append(math.hypot(*(q - region.centre)))
            path += float(np.linalg.norm(step))
    assert roam.reached_us is not None and roam.aims_drawn >= 10
    assert max(inside) <= region.radius_m + 0.1  # never strays past d_osens of the disc
    assert path > 2.0  # it moves on: the earlier controller stopped at the centre (path ~0)


def test_an_aim_point_not_reached_is_replaced():
    from mission.relays.potential import RegionRoam

    region = TargetRegion("tau", np.array([0.0, 0.0]), 0.2)
    roam = RegionRoam(region, 0.1, np.random.default_rng(4), give_up_s=4.0)
    first = roam.update(0, np.array([0.0, 0.0])).centre  # at the centre: draws an aim point
    assert math.hypot(*first) >= 0.1 and roam.aims_drawn == 1
    assert roam.update(3_900_000, np.array([0.0, 0.0])).centre is first  # blocked, still waiting
    assert roam.update(4_000_000, np.array([0.0, 0.0])).centre is not first and roam.aims_drawn == 2
