"""Cable-suspended load: hybrid automaton of Sec. 2.2-2.3 against closed forms."""

import dataclasses

import numpy as np
import pytest

from vehicles import load as ld
from vehicles import quadrotor as q
from vehicles.load import LoadMode
from vehicles.params import load_load_params, load_quadrotor_params

P = load_quadrotor_params()
LP = load_load_params()
G = P.gravity_m_s2
MQ, ML, L = P.mass_kg, LP.mass_kg, LP.cable_length_m
Z0 = LP.radius_m                       # r_l0 z = 0.038 m, Sec. 2.6.3


def thrust_cmd(thrust, n=1):
    z = np.zeros(n)
    return q.AttitudeCommand(z, z.copy(), z.copy(), np.full(n, float(thrust)))


def system(quad, load, rotor_total):
    quad, load = np.atleast_2d(quad).astype(float), np.atleast_2d(load).astype(float)
    return q.initial_state(P, quad, rotor_thrust_n=rotor_total / 4,
                           load=ld.initial_load_state(LP, quad, load, P.ground_height_m))


def run(state, cmd, seconds, record=None):
    for _ in range(round(seconds / 0.01)):
        state = q.step(P, state, cmd, 0.01, None, LP)
        if record is not None:
            record.append(state)
    return state


def test_experiment_1_load_defaults():
    assert (LP.mass_kg, LP.cable_length_m, LP.radius_m, LP.elasticity) == (0.178, 1.0, 0.038, 0.0)


def test_initial_mode_is_setup_inside_cable_length():
    s = system([-0.5, 0.5, 0.5], [0.0, 0.0, Z0], P.weight_n)      # (2.6), Sec. 2.6.3
    assert s.load.mode[0] == LoadMode.SETUP
    s = run(s, thrust_cmd(P.weight_n), 0.5)
    assert s.load.mode[0] == LoadMode.SETUP and s.load.tension_n[0] == 0.0
    np.testing.assert_array_equal(s.load.position[0], [0.0, 0.0, Z0])


def test_collision_impulse_matches_2_14():
    v = 0.5
    s = system([0.0, 0.0, Z0 + L - 0.004], [0.0, 0.0, Z0], P.weight_n)
    s = dataclasses.replace(s, velocity=np.array([[0.0, 0.0, v]]))
    # thrust = weight: the quadrotor coasts at v until the cable becomes taut (2.10)
    s = q.step(P, s, thrust_cmd(P.weight_n), 0.01, None, LP)
    delta = -MQ * ML * v / (MQ + ML)                               # (2.14), mu = z_W
    assert s.load.impulse_n_s[0] == pytest.approx(delta, rel=1e-9)
    # the jerk lifts the load: Setup -> Raise with a common velocity afterwards
    assert s.load.mode[0] == LoadMode.RAISE
    assert s.load.velocity[0, 2] > 0.0


def test_collision_reset_2_11_to_2_13_with_moving_load():
    rng = np.random.default_rng(3)
    mu = np.array([[0.3, -0.2, 0.93]])
    mu /= np.linalg.norm(mu)
    p_l = np.array([[0.0, 0.0, 2.0]])
    p_q = p_l + L * mu * (1 + 1e-6)
    v_q, v_l = rng.normal(size=(1, 3)), rng.normal(size=(1, 3))
    v_q += (2.0 + abs(((v_q - v_l) @ mu.T)[0, 0])) * mu             # separating
    out = ld.resolve_cable(LP, MQ, 0.0, Z0, p_q, v_q, p_l, v_l, np.array([LoadMode.SLACK], np.int8))
    pq1, vq1, pl1, vl1, mode, delta = out
    assert np.linalg.norm(pq1 - pl1) == pytest.approx(L, rel=1e-12)
    # perfectly inelastic (2.13) with k_e = 0, momentum conserved, impulse along mu
    assert ((vq1 - vl1) @ mu.T)[0, 0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(MQ * vq1 + ML * vl1, MQ * v_q + ML * v_l, atol=1e-12)
    vr = ((v_q - v_l) @ mu.T)[0, 0]
    assert delta[0] == pytest.approx(-MQ * ML / (MQ + ML) * vr, rel=1e-12)
    np.testing.assert_allclose(vq1, v_q + delta[0] / MQ * mu, atol=1e-12)      # (2.11)
    assert mode[0] == LoadMode.RAISE


def test_pull_tension_is_2_15_and_system_stays_at_rest():
    f = MQ * G + 0.6 * ML * G                                     # not enough to lift
    s = system([0.0, 0.0, Z0 + L], [0.0, 0.0, Z0], f)             # r_pull (2.8)
    s = run(s, thrust_cmd(f), 1.0)
    assert s.load.mode[0] == LoadMode.PULL
    assert s.load.tension_n[0] == pytest.approx(f - MQ * G, rel=1e-9)      # (2.15)
    np.testing.assert_allclose(s.position[0], [0.0, 0.0, Z0 + L], atol=1e-12)
    np.testing.assert_array_equal(s.load.position[0], [0.0, 0.0, Z0])


def test_pull_goes_to_setup_when_thrust_drops():
    s = system([0.0, 0.0, Z0 + L], [0.0, 0.0, Z0], MQ * G + 0.5)
    s = run(s, thrust_cmd(MQ * G + 0.5), 0.2)
    assert s.load.mode[0] == LoadMode.PULL
    s = run(s, thrust_cmd(0.8 * MQ * G), 0.2)                     # guard (2.17)
    assert s.load.mode[0] == LoadMode.SETUP and s.load.tension_n[0] == 0.0


def test_raise_at_rest_tension_equals_load_weight():
    f = (MQ + ML) * G
    s = system([1.0, 2.0, 1.5 + L], [1.0, 2.0, 1.5], f)           # load in the air, taut
    assert s.load.mode[0] == LoadMode.RAISE
    s = run(s, thrust_cmd(f), 2.0)
    assert s.load.mode[0] == LoadMode.RAISE
    assert s.load.tension_n[0] == pytest.approx(ML * G, rel=1e-9)          # (2.19)
    np.testing.assert_allclose(s.position[0], [1.0, 2.0, 1.5 + L], atol=1e-9)
    np.testing.assert_allclose(s.load.position[0], [1.0, 2.0, 1.5], atol=1e-9)
    # the accelerometer of the hovering quadrotor reads (F - T) / m_q = g
    np.testing.assert_allclose(q.specific_force_body(P, s)[0], [0, 0, G], atol=1e-9)


def test_pull_to_raise_lifts_load_with_closed_form_acceleration():
    f = 1.2 * (MQ + ML) * G
    s = system([0.0, 0.0, Z0 + L], [0.0, 0.0, Z0], f)
    s = run(s, thrust_cmd(f), 0.5)
    assert s.load.mode[0] == LoadMode.RAISE                                # guard (2.16)
    a = f / (MQ + ML) - G                                                  # joint body
    assert s.load.velocity[0, 2] == pytest.approx(a * 0.5, rel=1e-3)
    assert s.load.tension_n[0] == pytest.approx(ML * (a + G), rel=1e-9)    # (2.19)


def test_slack_ballistic_load_then_retaut_collision():
    f = MQ * G
    drop = 0.5
    s = system([0.0, 0.0, 5.0], [0.0, 0.0, 5.0 - L + drop], f)             # slack, airborne
    assert s.load.mode[0] == LoadMode.SLACK
    states = []
    run(s, thrust_cmd(f), 0.6, states)
    t_star = np.sqrt(2 * drop / G)                                         # ballistic to taut
    k_taut = next(i for i, st in enumerate(states) if st.load.mode[0] != LoadMode.SLACK)
    assert (k_taut + 1) * 0.01 == pytest.approx(t_star, abs=0.01)
    before = states[k_taut - 1]
    t = (k_taut) * 0.01
    assert before.load.position[0, 2] == pytest.approx(5.0 - L + drop - 0.5 * G * t ** 2, abs=1e-9)
    np.testing.assert_allclose(before.position[0], [0.0, 0.0, 5.0], atol=1e-9)
    # impulse (2.14) with the relative velocity at the 1 ms substep that detects (2.10)
    m_red = MQ * ML / (MQ + ML)
    delta = states[k_taut].load.impulse_n_s[0]
    assert -delta == pytest.approx(m_red * G * t_star, abs=m_red * G * 1e-3)
    assert states[k_taut].load.mode[0] == LoadMode.RAISE


def test_slack_load_lands_into_setup():
    s = system([0.0, 0.0, 0.9], [0.0, 0.0, 0.4], MQ * G)
    s = run(s, thrust_cmd(MQ * G), 0.5)
    assert s.load.mode[0] == LoadMode.SETUP
    np.testing.assert_array_equal(s.load.velocity[0], 0.0)
    assert s.load.position[0, 2] == Z0


def test_detached_row_matches_vehicle_without_load():
    quads = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, Z0 + L]])
    loads = np.array([[0.0, 0.0, Z0], [3.0, 0.0, Z0]])
    f = MQ * G + 0.5
    with_load = q.initial_state(P, quads, rotor_thrust_n=f / 4, load=ld.initial_load_state(
        LP, quads, loads, attached=np.array([False, True])))
    without = q.initial_state(P, quads, rotor_thrust_n=f / 4)
    a = run(with_load, thrust_cmd(f, 2), 0.3)
    b = without
    for _ in range(30):
        b = q.step(P, b, thrust_cmd(f, 2), 0.01)
    assert a.load.mode[0] == LoadMode.DETACHED and a.load.tension_n[0] == 0.0
    np.testing.assert_array_equal(a.position[0], b.position[0])
    assert a.load.mode[1] == LoadMode.PULL


def test_slow_arrival_at_r_pull_enters_pull_not_a_hop():
    # hop speed m_q v / (m_q + m_l) below g h is absorbed by the ground (docs/vehicles.md)
    v = 0.005
    f = MQ * G + 0.3
    s = system([0.0, 0.0, Z0 + L - 1e-5], [0.0, 0.0, Z0], f)
    s = dataclasses.replace(s, velocity=np.array([[0.0, 0.0, v]]))
    s = run(s, thrust_cmd(f), 0.2)
    assert s.load.mode[0] == LoadMode.PULL
    np.testing.assert_array_equal(s.load.position[0], [0.0, 0.0, Z0])
    assert s.load.tension_n[0] == pytest.approx(0.3, rel=1e-9)


# --- placing the load: contact on the way down, release (docs/vehicles.md) -----------------
def hanging(height, v=(0.0, 0.0, 0.0)):
    """The load hanging at rest in Raise ``height`` above its resting height, quad above it."""
    s = system([0.0, 0.0, Z0 + height + L], [0.0, 0.0, Z0 + height], (MQ + ML) * G)
    assert s.load.mode[0] == LoadMode.RAISE
    v = np.array([v], dtype=float)
    return dataclasses.replace(s, velocity=v, load=dataclasses.replace(s.load, velocity=v.copy()))


def test_slow_descent_sets_the_load_down_and_it_rests_in_setup():
    s = hanging(0.05)
    # 0.1 N short of the system's weight: the pair sinks at 0.14 m/s^2
    cmd = thrust_cmd((MQ + ML) * G - 0.1)
    steps = 0
    while s.load.mode[0] == LoadMode.RAISE and steps < 200:
        s, steps = q.step(P, s, cmd, 0.01, None, LP), steps + 1
    # (2.20) Raise -> Pull at the touchdown; the quadrotor still sinking, the cable cannot
    # push and goes slack in the same substep, (2.17) Pull -> Setup
    assert 50 < steps < 200 and s.load.mode[0] == LoadMode.SETUP
    np.testing.assert_array_equal(s.load.position[0], [0.0, 0.0, Z0])   # inelastic, no sliding
    s = run(s, thrust_cmd(MQ * G - 0.05), 1.0)                           # the quad alone sinks
    assert s.load.mode[0] == LoadMode.SETUP and s.load.tension_n[0] == 0.0
    np.testing.assert_array_equal(s.load.position[0], [0.0, 0.0, Z0])
    np.testing.assert_array_equal(s.load.velocity[0], 0.0)


def test_touchdown_with_the_quadrotor_stopped_is_pull():
    p_l, v_l = np.array([[0.0, 0.0, Z0 - 1e-4]]), np.array([[0.0, 0.0, -0.01]])
    p_q, v_q = p_l + [0.0, 0.0, L], np.zeros((1, 3))
    out = ld.resolve_cable(LP, MQ, G * 1e-3, Z0, p_q, v_q, p_l, v_l, np.array([LoadMode.RAISE], np.int8))
    assert out[4][0] == LoadMode.PULL and out[2][0, 2] == Z0             # (2.20), Dom(Pull)


def test_load_released_on_the_ground_stays_where_it_rests():
    s = system([0.2, 0.0, Z0 + 0.6], [0.0, 0.0, Z0], MQ * G)       # Setup, cable slack
    s = dataclasses.replace(s, load=ld.release(s.load, np.array([True])))
    cmd = q.AttitudeCommand(np.zeros(1), np.full(1, 0.3), np.zeros(1), np.full(1, 1.3 * MQ * G))
    s = run(s, cmd, 2.0)                                          # the quad flies off, far past l
    assert np.linalg.norm(s.position[0] - s.load.position[0]) > 2 * L
    assert s.load.mode[0] == LoadMode.DETACHED and s.load.tension_n[0] == 0.0
    np.testing.assert_array_equal(s.load.position[0], [0.0, 0.0, Z0])


def test_load_released_in_the_air_falls_ballistically_and_rests():
    height, vx = 0.5, 0.4
    s = hanging(height, (vx, 0.0, 0.0))
    s = dataclasses.replace(s, load=ld.release(s.load, np.array([True])))
    fall_s = np.sqrt(2 * height / G)                              # 0.319 s
    record = []
    s = run(s, thrust_cmd(MQ * G), 1.0, record)
    landed = next(k for k, r in enumerate(record) if r.load.velocity[0, 2] == 0.0)
    assert abs((landed + 1) * 0.01 - fall_s) <= 0.01 + 1e-9           # lands within the bus step
    assert s.load.mode[0] == LoadMode.DETACHED
    # rests where the parabola met the ground (inelastic landing: no bounce, no slide)
    assert s.load.position[0, 0] == pytest.approx(vx * fall_s, abs=vx * 1e-3)
    assert s.load.position[0, 2] == Z0
    np.testing.assert_array_equal(s.load.velocity[0], 0.0)
