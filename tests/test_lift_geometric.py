"""Geometric controller (2.32)-(2.40) on the rigid body (2.3)."""

import numpy as np
import pytest

from mission.lift.geometric import (
    RigidBodyState,
    desired_rotation,
    geometric_control,
    geometric_rates,
    hat,
    system_mass,
    vee,
)
from mission.lift.modes import LiftMode
from mission.lift.params import load_params
from mission.lift.trajectory import LiftTrajectory, Segment, evaluate

P = load_params()
G, MQ, J = P.gravity, P.quad_mass, P.inertia
E3 = np.array([0.0, 0.0, 1.0])


def expm_so3(w):
    th = np.linalg.norm(w)
    if th < 1e-12:
        return np.eye(3) + hat(w)
    k = hat(w / th)
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k


def test_hat_vee_and_desired_rotation():
    v = np.array([0.3, -1.2, 2.0])
    np.testing.assert_allclose(hat(v) @ [1.0, 2.0, 3.0], np.cross(v, [1.0, 2.0, 3.0]))
    np.testing.assert_allclose(vee(hat(v)), v)
    z = np.array([0.2, -0.1, 1.0]) / np.linalg.norm([0.2, -0.1, 1.0])
    rd = desired_rotation(z)
    np.testing.assert_allclose(rd.T @ rd, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rd[:, 2], z)
    assert rd[0, 1] == pytest.approx(0.0, abs=1e-12)  # y_B,des is normal to x_B,des = x_W (psi = 0), (2.36)


def test_system_mass_by_mode():
    assert system_mass(LiftMode.SETUP, MQ, 0.178) == MQ
    assert system_mass(LiftMode.PULL, MQ, 0.178) == system_mass(LiftMode.RAISE, MQ, 0.178) == MQ + 0.178


def test_hover_equilibrium():
    s = RigidBodyState(np.array([0, 0, 1.0]), np.zeros(3), np.eye(3), np.zeros(3))
    u = geometric_control(s, [0, 0, 1.0], np.zeros(3), np.zeros(3), np.zeros(3), MQ, J, P.geometric, G)
    assert u.thrust == pytest.approx(MQ * G)
    np.testing.assert_allclose(u.moment, 0.0, atol=1e-12)


def test_attitude_error_produces_restoring_moment():
    tilt = expm_so3([0.2, 0.0, 0.0])  # rolled about +x_B
    s = RigidBodyState(np.zeros(3), np.zeros(3), tilt, np.zeros(3))
    u = geometric_control(s, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), MQ, J, P.geometric, G)
    assert u.moment[0] == pytest.approx(-P.geometric.k_r[0] * np.sin(0.2), rel=1e-9)  # -K_R e_R, (2.37)


def test_closed_loop_tracks_min_jerk_segment():
    # Rigid body (2.3) at 1 kHz; start 0.1 m off and tilted; follow a 4 s segment.
    traj = LiftTrajectory((Segment(0.0, 4.0, np.array([-0.5, 0.5, 0.5]), np.array([0.0, 0.0, 1.038])),))
    r, v, rot, w = np.array([-0.4, 0.5, 0.5]), np.zeros(3), expm_so3([0.1, -0.1, 0.0]), np.zeros(3)
    dt, err = 1e-3, []
    for k in range(6000):
        ref = evaluate(traj, k * dt)
        s = RigidBodyState(r, v, rot, w)
        u = geometric_control(s, ref.position, ref.velocity, ref.acceleration, ref.jerk, MQ, J, P.geometric, G)
        a = u.thrust * rot[:, 2] / MQ - G * E3
        dw = np.linalg.solve(J, u.moment - np.cross(w, J @ w))
        r, v = r + v * dt, v + a * dt
        rot, w = rot @ expm_so3(w * dt), w + dw * dt
        err.append(np.linalg.norm(r - ref.position))
    assert err[-1] < 5e-3
    assert max(err[1000:]) < 0.08
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_rate_setpoint_through_the_fcu_rate_loop_is_2_40(seed):
    """Omega_cmd = Omega_des - K_Omega^-1 K_R e_R in M = Omega x J Omega - K_Omega (Omega - Omega_cmd)
    gives the moment of (2.40) when the rate loop's K_Omega is the controller's."""
    rng = np.random.default_rng(seed)
    s = RigidBodyState(rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), expm_so3(rng.uniform(-0.4, 0.4, 3)),
                       rng.uniform(-1, 1, 3))
    ref = [rng.uniform(-1, 1, 3) for _ in range(4)]
    mass = MQ + rng.uniform(0.0, 0.2)
    u = geometric_control(s, *ref, mass, J, P.geometric, G)
    r = geometric_rates(s, *ref, mass, P.geometric, G)
    w = s.angular_velocity
    fcu = np.cross(w, J @ w) - P.geometric.k_omega * (w - r.body_rate)
    np.testing.assert_allclose(fcu, u.moment, rtol=0, atol=1e-12)
    assert r.thrust == u.thrust
    np.testing.assert_array_equal(r.rotation_des, u.rotation_des)


def test_gains_of_2_40_are_the_fcu_rate_loop_gains_not_table_4_4():
    from vehicles.params import load_quadrotor_params

    fcu = load_quadrotor_params()
    # the equivalence above needs the vehicle's rate gain; Table 4.4's 0.17 I is (4.41)'s
    np.testing.assert_array_equal(P.geometric.k_omega, fcu.k_omega)
    jxx = J[0, 0]
    assert np.sqrt(P.geometric.k_r[0] / jxx) == pytest.approx(20.0, rel=0.01)          # omega_n, rad/s
    assert P.geometric.k_omega[0] / (2 * np.sqrt(P.geometric.k_r[0] * jxx)) == pytest.approx(0.9, abs=0.01)
