"""Quadrotor rigid body (2.3), rotors and FCU attitude loop against closed forms."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from bridge.geometry import (euler_zxy_from_rotation, quaternion_from_rotation, rotation_from_euler_zxy,
                             rotation_from_quaternion)
from vehicles import quadrotor as q
from vehicles.params import load_quadrotor_params, substeps
from vehicles.rotor import allocation_matrix, lag_factor, mixer_matrix
from vehicles.so3 import cayley_so3, expm_so3

P = load_quadrotor_params()
G = P.gravity_m_s2


def run(state, command, seconds, dt=0.01):
    for _ in range(round(seconds / dt)):
        state = q.step(P, state, command, dt)
    return state


def command(roll=0.0, pitch=0.0, yaw_rate=0.0, thrust=None, armed=None, n=1):
    thrust = P.weight_n if thrust is None else thrust
    full = lambda x: np.full(n, float(x))
    return q.AttitudeCommand(full(roll), full(pitch), full(yaw_rate), full(thrust),
                             None if armed is None else np.full(n, armed))


def hovering(n=1, z=2.0):
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n)
    pos[:, 2] = z
    return q.initial_state(P, pos, rotor_thrust_n=P.weight_n / 4)


def test_table_4_4_parameters():
    assert P.mass_kg == 0.531
    np.testing.assert_array_equal(np.diag(P.inertia_kg_m2), [3.6e-3, 3.6e-3, 7.1e-3])
    assert P.arm_length_m == 0.17
    # the 200 g max payload (Sec. 2.6.2) hovers at half the total thrust
    assert P.max_total_thrust_n == pytest.approx(2 * (P.mass_kg + P.max_payload_kg) * G, rel=0.01)


def test_hover_thrust_equals_weight_and_position_holds():
    s = run(hovering(3), command(n=3), 3.0)
    np.testing.assert_allclose(s.rotor_thrust.sum(axis=1), P.weight_n, rtol=1e-12)
    np.testing.assert_allclose(s.position, hovering(3).position, atol=1e-9)
    np.testing.assert_allclose(q.specific_force_body(P, s), [[0, 0, G]] * 3, atol=1e-9)


def test_free_fall_with_zero_thrust():
    s = q.initial_state(P, [[0.0, 0.0, 50.0]])          # rotors at rest
    s = run(s, command(thrust=0.0), 2.0)
    assert s.position[0, 2] == pytest.approx(50.0 - 0.5 * G * 2.0 ** 2, abs=1e-9)
    assert s.velocity[0, 2] == pytest.approx(-G * 2.0, abs=1e-9)
    np.testing.assert_allclose(q.specific_force_body(P, s), 0.0, atol=1e-12)


@pytest.mark.parametrize("roll,pitch", [(0.2, 0.0), (-0.35, 0.0), (0.0, 0.3), (0.15, -0.2)])
def test_held_attitude_gives_g_tan_lateral_acceleration(roll, pitch):
    # (2.49) with psi = 0: m a = [F s_th, -F c_th s_phi, F c_th c_phi - m g]
    thrust = P.weight_n / (np.cos(roll) * np.cos(pitch))
    s = run(hovering(), command(roll=roll, pitch=pitch, thrust=thrust), 1.5)
    phi, theta, psi = euler_zxy_from_rotation(s.rotation)
    assert phi[0] == pytest.approx(roll, abs=1e-6) and theta[0] == pytest.approx(pitch, abs=1e-6)
    assert abs(psi[0]) < 1e-7          # heading hold at zero yaw-rate command
    expected = G * np.array([np.tan(pitch) / np.cos(roll), -np.tan(roll), 0.0])
    c, s_ = np.cos(psi[0]), np.sin(psi[0])
    expected = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ expected
    np.testing.assert_allclose(s.acceleration[0], expected, atol=1e-6)


def test_yaw_rate_command_is_tracked():
    s = run(hovering(), command(yaw_rate=1.0), 3.0)
    world_rate = s.rotation[0] @ s.angular_rate[0]
    np.testing.assert_allclose(world_rate, [0.0, 0.0, 1.0], atol=1e-3)


def test_torque_free_spin_conserves_energy_and_momentum():
    s = q.initial_state(P, [[0.0, 0.0, 1000.0]])
    s = dataclasses.replace(s, angular_rate=np.array([[3.0, 1.0, 5.0]]))
    jd = np.diag(P.inertia_kg_m2)
    e0 = 0.5 * np.sum(jd * s.angular_rate ** 2)
    l0 = s.rotation[0] @ (jd * s.angular_rate[0])
    s = run(s, command(thrust=0.0, armed=False), 10.0)
    e1 = 0.5 * np.sum(jd * s.angular_rate ** 2)
    l1 = s.rotation[0] @ (jd * s.angular_rate[0])
    assert abs(e1 - e0) / e0 < 1e-9
    assert np.linalg.norm(l1 - l0) / np.linalg.norm(l0) < 1e-6
    np.testing.assert_allclose(s.rotation[0].T @ s.rotation[0], np.eye(3), atol=1e-13)


def test_rests_on_ground_without_jitter_when_thrust_below_weight():
    s = q.initial_state(P, [[1.0, 2.0, 0.0]])
    for _ in range(100):
        s = q.step(P, s, command(thrust=0.8 * P.weight_n, roll=0.3), 0.01)
        assert s.position[0, 2] == 0.0 and np.all(s.velocity == 0.0)
    assert s.on_ground[0]
    np.testing.assert_array_equal(s.position[0], [1.0, 2.0, 0.0])
    np.testing.assert_allclose(q.specific_force_body(P, s)[0], [0.0, 0.0, G], atol=1e-12)


def test_takeoff_matches_rotor_lag_closed_form():
    f_c = 1.25 * P.weight_n
    tau = P.rotor_time_constant_s
    s = run(q.initial_state(P, [[0.0, 0.0, 0.0]]), command(thrust=f_c), 1.0)
    # F(t) = f_c (1 - exp(-t / tau)); lift-off when F = m g
    t_off = -tau * np.log(1.0 - P.weight_n / f_c)
    z = quad(lambda u: (1.0 - u) * (f_c * -np.expm1(-u / tau) / P.mass_kg - G), t_off, 1.0)[0]
    # the lag is held over each 1 ms substep: O(h) error on the lift-off instant
    assert s.position[0, 2] == pytest.approx(z, rel=5e-3)
    assert not s.on_ground[0]


def test_landing_comes_to_rest_flat_without_bounce():
    s = q.initial_state(P, [[0.0, 0.0, 0.5]])
    s = dataclasses.replace(s, rotation=rotation_from_euler_zxy(np.array([0.2]), np.array([0.1]),
                                                            np.array([0.7])))
    s = run(s, command(thrust=0.0, armed=False), 1.0)
    assert s.position[0, 2] == 0.0 and np.all(s.velocity == 0.0) and s.on_ground[0]
    roll, pitch, yaw = euler_zxy_from_rotation(s.rotation)
    assert abs(roll[0]) < 1e-12 and abs(pitch[0]) < 1e-12 and yaw[0] == pytest.approx(0.7)


def test_disarmed_rotors_spin_down_with_lag():
    s = run(hovering(), command(armed=False), 0.05)
    expected = P.weight_n / 4 * np.exp(-0.05 / P.rotor_time_constant_s)
    np.testing.assert_allclose(s.rotor_thrust[0], expected, rtol=1e-9)


def test_rotor_saturation_bounds_thrust():
    s = run(hovering(), command(thrust=100.0), 0.3)
    assert np.all(s.rotor_thrust <= P.max_thrust_n + 1e-12)
    assert s.rotor_thrust.sum() == pytest.approx(P.max_total_thrust_n * -np.expm1(-0.3 / 0.02), rel=1e-6)


def test_mixer_inverts_allocation_and_plus_geometry():
    a = allocation_matrix(P)
    np.testing.assert_allclose(a @ mixer_matrix(P), np.eye(4), atol=1e-12)
    # left rotor (+y) rolls the body about +x; rear rotor (-x) pitches about +y (nose down)
    np.testing.assert_allclose(a[:, 1], [1.0, P.arm_length_m, 0.0, -P.drag_to_thrust_m])
    np.testing.assert_allclose(a[:, 2], [1.0, 0.0, P.arm_length_m, P.drag_to_thrust_m])
    assert lag_factor(P, 1e-3) == pytest.approx(1 - np.exp(-1e-3 / 0.02))


def test_bus_step_must_be_multiple_of_physics_step():
    assert substeps(0.01, 1000) == 10
    with pytest.raises(ValueError):
        q.step(P, hovering(), command(), 0.0105)


def test_quaternion_and_euler_helpers_round_trip():
    rng = np.random.default_rng(7)
    r = expm_so3(rng.normal(size=(20, 3)))
    quat = quaternion_from_rotation(r)
    assert np.all(quat[:, 0] >= 0.0)
    np.testing.assert_allclose(rotation_from_quaternion(quat), r, atol=1e-12)
    angles = rng.uniform(-1.2, 1.2, size=(3, 20))
    np.testing.assert_allclose(euler_zxy_from_rotation(rotation_from_euler_zxy(*angles)), angles, atol=1e-12)
    # quarter turn about z: w = cos(pi/4), z = sin(pi/4)
    np.testing.assert_allclose(quaternion_from_rotation(rotation_from_euler_zxy(
        np.zeros(1), np.zeros(1), np.full(1, np.pi / 2))), [[np.sqrt(0.5), 0, 0, np.sqrt(0.5)]])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
def test_cayley_step_is_orthogonal_and_matches_exponential(w):
    phi = np.array([w]) * 1e-2
    c = cayley_so3(phi)
    np.testing.assert_allclose(c[0].T @ c[0], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(c, expm_so3(phi), atol=1e-13)


@settings(max_examples=15, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-2.0, 2.0), st.floats(0.0, 14.0))
def test_random_setpoints_keep_rotation_on_so3(roll, pitch, yaw_rate, thrust):
    s = run(hovering(z=100.0), command(roll, pitch, yaw_rate, thrust), 0.3)
    rtr = np.einsum("nji,njk->nik", s.rotation, s.rotation)
    np.testing.assert_allclose(rtr, np.eye(3)[None], atol=1e-13)
    assert np.all(np.isfinite(s.position))
