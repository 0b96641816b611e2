"""Geometric controller (2.32)-(2.40) on the rigid body (2.3)."""

import numpy as np
import pytest

from mission.lift.geometric import (
    RigidBodyState,
    desired_rotation,
    geometric_control,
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
    assert u.moment[0] == pytest.approx(-0.25 * np.sin(0.2), rel=1e-9)  # -K_R e_R, (2.37) with Table 4.4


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
