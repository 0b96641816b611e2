"""Cascade controller by dynamic inversion (2.46)-(2.51)."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge.geometry import rotation_from_euler_zxy
from mission.lift.cascade import (
    CascadeGains,
    CascadeInput,
    bumpless_integral,
    cable_force,
    cascade_command,
    integrate_error,
)
from mission.kit.inversion import invert_dynamics
from mission.lift.modes import LiftMode

G = 9.81
MQ, ML = 0.531, 0.178
E3 = np.array([0.0, 0.0, 1.0])
GAINS = CascadeGains(k_p=np.array([4.0, 4.0, 9.0]), k_v=np.array([4.0, 4.0, 6.0]), k_yaw=1.0)


def obs(mode, r_q=(0.0, 0.0, 1.038), r_l=(0.0, 0.0, 0.038), last_thrust=MQ * G, a_l=(0.0, 0.0, 0.0), yaw=0.0):
    return CascadeInput(
        np.array(r_q), np.zeros(3), rotation_from_euler_zxy(0.0, 0.0, yaw), np.array(r_l), np.array(a_l), mode,
        last_thrust, MQ, ML, G,
    )


vec = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60, deadline=None)
@given(vec, vec, st.floats(-np.pi, np.pi))
def test_inversion_reproduces_commanded_acceleration(a_q, t_mu, yaw):
    # Applying (phi, theta, F) through (2.48) in (2.46) must give back a_q exactly.
    roll, pitch, thrust = invert_dynamics(a_q, t_mu, MQ, yaw, G)
    r = rotation_from_euler_zxy(roll, pitch, yaw)
    np.testing.assert_allclose((thrust * r[:, 2] - t_mu) / MQ - G * E3, a_q, atol=1e-9)


def test_hover_thrust_by_mode():
    ref = (np.array([0.0, 0.0, 1.038]), np.zeros(3), np.zeros(3))
    setup = cascade_command(obs(LiftMode.SETUP), *ref, GAINS)
    assert (setup.roll, setup.pitch, setup.yaw_rate) == pytest.approx((0.0, 0.0, 0.0))
    assert setup.thrust == pytest.approx(MQ * G)
    raise_ = cascade_command(obs(LiftMode.RAISE), *ref, GAINS)
    assert raise_.thrust == pytest.approx((MQ + ML) * G)
    no_switch = cascade_command(obs(LiftMode.SETUP), *ref, replace(GAINS, switching=False))
    assert no_switch.thrust == pytest.approx((MQ + ML) * G)


def test_pull_mode_tension_term_integrates_thrust():
    # In Pull, T comes from (2.15) with the last thrust: F_k = F_{k-1} + m_q a_q.
    f_prev = MQ * G + 0.4
    ref = (np.array([0.0, 0.0, 1.038 + 0.05]), np.zeros(3), np.zeros(3))
    cmd = cascade_command(obs(LiftMode.PULL, last_thrust=f_prev), *ref, GAINS)
    assert cmd.thrust == pytest.approx(f_prev + MQ * 9.0 * 0.05)


def test_pull_mode_with_sinking_quadrotor_reads_slack():
    # Thrust below m_q g leaves no tension: command equals the Setup one.
    ref = (np.array([0.0, 0.0, 1.038]), np.zeros(3), np.zeros(3))
    cmd = cascade_command(obs(LiftMode.PULL, last_thrust=0.8 * MQ * G), *ref, GAINS)
    assert cmd.thrust == pytest.approx(MQ * G)


def test_raise_tension_uses_load_acceleration():
    ref = (np.array([0.0, 0.0, 1.038]), np.zeros(3), np.zeros(3))
    cmd = cascade_command(obs(LiftMode.RAISE, a_l=(0.0, 0.0, 0.5)), *ref, GAINS)
    assert cmd.thrust == pytest.approx(MQ * G + ML * (G + 0.5))


def test_yaw_hold_and_heading_frame():
    ref = (np.array([1.0, 0.0, 1.038]), np.zeros(3), np.zeros(3))
    cmd = cascade_command(obs(LiftMode.SETUP, yaw=np.pi / 2), *ref, GAINS)
    assert cmd.yaw_rate == pytest.approx(-np.pi / 2)
    # Nose on +y_W: (2.50) in the heading frame still tilts z_B towards +x_W, not +y_W.
    assert cmd.rotation[0, 2] > 0.0 and abs(cmd.rotation[1, 2]) < 1e-9


def test_tilt_and_vertical_force_limits():
    ref = (np.array([50.0, 0.0, -50.0]), np.zeros(3), np.zeros(3))
    cmd = cascade_command(obs(LiftMode.SETUP), *ref, GAINS)
    tilt = np.arccos(cmd.rotation[2, 2])
    assert tilt == pytest.approx(GAINS.limits.max_tilt)
    assert cmd.thrust * np.cos(tilt) == pytest.approx(GAINS.limits.min_vertical_force * MQ * G)


def test_closed_loop_point_mass_tracks_reference():
    # Ideal attitude loop: the quad follows (2.46) with T = 0; error from 0.2 m offset decays.
    from mission.lift.trajectory import LiftTrajectory, Segment, evaluate

    traj = LiftTrajectory((Segment(0.0, 4.0, np.array([-0.5, 0.5, 0.5]), np.array([0.0, 0.0, 1.038])),))
    r, v, dt = np.array([-0.3, 0.5, 0.5]), np.zeros(3), 0.01
    errors = []
    for k in range(600):
        ref = evaluate(traj, k * dt)
        o = CascadeInput(r, v, np.eye(3), np.zeros(3), np.zeros(3), LiftMode.SETUP, MQ * G, MQ, ML, G)
        cmd = cascade_command(o, ref.position, ref.velocity, ref.acceleration, GAINS)
        a = cmd.thrust * cmd.rotation[:, 2] / MQ - G * E3
        v = v + a * dt
        r = r + v * dt
        errors.append(np.linalg.norm(r - evaluate(traj, (k + 1) * dt).position))
    assert max(errors) <= 0.2 + 1e-9
    assert errors[-1] < 2e-3


def test_no_switching_feed_forward_is_the_load_weight_in_every_mode():
    # Experiment 2 (decision 9): T mu = m_l g e3 whatever the mode and cable angle.
    for mode in LiftMode:
        f = cable_force(obs(mode, r_q=(-0.5, 0.5, 0.5)), switching=False)
        np.testing.assert_allclose(f, ML * G * E3)


def test_bumpless_hand_over_keeps_the_thrust_vector():
    gains = replace(GAINS, k_i=np.array([2.0, 2.0, 4.0]))
    ref = (np.array([-0.4, 0.5, 0.55]), np.array([0.1, 0.0, 0.05]), np.zeros(3))
    o = obs(LiftMode.SETUP, r_q=(-0.5, 0.5, 0.5))
    integral = np.array([0.01, -0.02, 0.03])
    before = cascade_command(o, *ref, gains, integral)             # takeoff controller, T = 0 in Setup
    handed = bumpless_integral(integral, cable_force(o, switching=False), MQ, gains)
    after = cascade_command(o, *ref, replace(gains, switching=False), handed)
    assert (after.roll, after.pitch, after.thrust) == pytest.approx((before.roll, before.pitch, before.thrust), abs=1e-12)
    # and K_i I now holds the feed-forward with the opposite sign: -m_l g / m_q on z
    assert gains.k_i[2] * handed[2] - gains.k_i[2] * integral[2] == pytest.approx(-ML * G / MQ)


def test_error_integral_is_clamped_in_acceleration():
    gains = replace(GAINS, k_i=np.array([2.0, 0.0, 4.0]), integral_limit=1.0)
    i = np.zeros(3)
    for _ in range(1000):
        i = integrate_error(i, [1.0, 1.0, -1.0], [0.0, 0.0, 0.0], 0.01, gains)
    np.testing.assert_allclose(gains.k_i * i, [1.0, 0.0, -1.0])
    assert i[1] == 0.0  # no gain, no integral


@pytest.mark.slow
def test_integral_action_removes_a_constant_force_offset():
    # PD alone leaves m_l g / (m_q k_p) of offset under an unmodelled weight; PID removes it.
    def final_error(k_i):
        gains = replace(GAINS, k_i=np.array([0.0, 0.0, k_i]))
        r, v, i, dt = 1.0, 0.0, np.zeros(3), 0.001
        for _ in range(30000):
            o = replace(obs(LiftMode.SETUP), r_q=np.array([0.0, 0.0, r]), v_q=np.array([0.0, 0.0, v]))
            i = integrate_error(i, [0.0, 0.0, 1.0], o.r_q, dt, gains) if k_i else i
            cmd = cascade_command(o, np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3), gains, i if k_i else None)
            v += (cmd.thrust / (MQ + ML) - G) * dt   # the load rides along, unknown to the controller
            r += v * dt
        return 1.0 - r
    assert final_error(0.0) == pytest.approx(ML * G / (MQ * 9.0), rel=0.02)
    assert abs(final_error(4.0)) < 1e-3
