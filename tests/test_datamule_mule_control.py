"""The data mule's controller (4.39)-(4.42) and its thrust map (docs/datamule.md, Part B).

Closed forms of (4.39)-(4.42) with the sign of (4.42) fixed; the vehicle's rate loop fed
Omega_cmd = -K_Omega^-1 K_R e_R gives the moment (4.41); the hover-thrust estimate keeps
the k_v = 0.01 vertical channel from running away on a vehicle whose thrust map is off.
"""

from __future__ import annotations

import numpy as np
import pytest

from bridge.geometry import rotation_from_euler_zxy
from mission.datamule.mule_control import (
    HoverThrustEstimator, MuleGains, mule_command, reference_attitude,
)
from vehicles.attitude_control import AttitudeCommand, attitude_moment, prepare_setpoint
from vehicles.batch import with_overrides
from vehicles.params import load_quadrotor_params

G = 9.81
GAINS = MuleGains()   # Table 4.4


def _rotation(roll=0.0, pitch=0.0, yaw=0.0) -> np.ndarray:
    return rotation_from_euler_zxy(np.array(roll), np.array(pitch), np.array(yaw))


def test_table_4_4_gains():
    assert (GAINS.k_a, GAINS.k_v, GAINS.k_r, GAINS.k_omega) == (0.85, 0.01, 0.25, 0.17)


def test_reference_attitude_4_40_tilts_the_thrust_along_a():
    for yaw in (0.0, 0.8, -2.0):
        a = np.array([0.3, -0.2, 0.0])
        roll, pitch = reference_attitude(a, yaw, G)
        thrust_dir = _rotation(roll, pitch, yaw) @ np.array([0.0, 0.0, 1.0])
        # small angles: the horizontal specific force g R u3 is a (to second order)
        np.testing.assert_allclose(G * thrust_dir[:2] / thrust_dir[2], a[:2], atol=2e-3)
    assert reference_attitude([1.0, 0.0, 0.0], 0.0, G) == pytest.approx((0.0, 1.0 / G))
    assert reference_attitude([0.0, 1.0, 0.0], 0.0, G) == pytest.approx((-1.0 / G, 0.0))


def test_mule_command_4_39_to_4_42():
    cmd = mule_command([2.0, 0.0, 0.0], [0.1, 0.2, -0.5], np.eye(3), 0.0, GAINS, G)
    np.testing.assert_allclose(cmd.a, [0.85 - 0.1, -0.2, 0.5])               # (4.39): k_a u_v - r_dot
    assert cmd.pitch_ref == pytest.approx(0.75 / G) and cmd.roll_ref == pytest.approx(0.2 / G)
    np.testing.assert_allclose(cmd.e_r, [-0.2 / G, -0.75 / G, 0.0])
    np.testing.assert_allclose(cmd.body_rate, -(0.25 / 0.17) * cmd.e_r)
    # (4.42) with the sign fixed: thrust up, and more of it while sinking (a_z > 0)
    assert cmd.specific_thrust == pytest.approx(G + 0.01 * 0.5)
    printed = -(G + 0.01 * 0.5)                                               # F = -m_q (g + k_v a_z)
    assert printed < 0 < cmd.specific_thrust


def test_hover_is_v_zero_and_yaw_is_held():
    cmd = mule_command(np.zeros(3), [0.4, 0.0, 0.0], _rotation(yaw=0.2), 0.0, GAINS, G)
    np.testing.assert_allclose(cmd.a, [-0.4, 0.0, 0.0])                       # brake only
    assert cmd.e_r[2] == pytest.approx(0.2)
    assert cmd.body_rate[2] == pytest.approx(-0.25 / 0.17 * 0.2)             # yaw back to gamma_o


def test_rate_loop_with_table_4_4_k_omega_is_4_41():
    """The vehicle's rate mode M = Omega x J Omega - K_Omega (Omega - Omega_cmd), fed our
    Omega_cmd, gives M = -K_R e_R - K_Omega Omega of (4.41) plus the gyroscopic term."""
    params = with_overrides(load_quadrotor_params(), {"k_omega": [0.17, 0.17, 0.17]})
    r = _rotation(0.05, -0.03, 0.1)
    omega = np.array([0.3, -0.2, 0.1])
    cmd = mule_command([1.0, 1.0, 0.0], [0.2, 0.0, 0.0], r, 0.0, GAINS, G)
    command = AttitudeCommand(np.zeros(1), np.zeros(1), np.zeros(1), np.array([5.0]), np.array([True]),
                              body_rate_rad_s=cmd.body_rate[None, :])
    sp = prepare_setpoint(params, command)
    gyro = np.cross(omega, np.diag(params.inertia_kg_m2) * omega)[None, :]
    moment = attitude_moment(sp, r[None], omega[None], gyro, np.ones((1, 1)), np.zeros((1, 1)))[0]
    np.testing.assert_allclose(moment, gyro[0] - 0.25 * cmd.e_r - 0.17 * omega, atol=1e-12)


def _vertical_flight(gain_error: float, estimate: bool, settle_s: float = 10.0, seconds: float = 30.0,
                     dt: float = 0.01):
    """A vehicle whose thrust map is off by ``gain_error``: ``settle_s`` of a height hold (as the
    mule's settle phase) while the estimate converges, then ``seconds`` of (4.42) at hover
    (a_z = -z_dot). Returns the height change and z_dot over the (4.42) part, and k."""
    k_true = 27.12 * (1.0 + gain_error)            # m/s^2 per unit command (14.4 N / 0.531 kg)
    hte = HoverThrustEstimator(27.12, tau_s=3.0, dt_s=dt, delay_steps=1)
    rng = np.random.default_rng(1)
    z, vz, vz_meas_prev = 0.0, 0.0, 0.0
    settle = int(settle_s / dt)
    z_start = None
    for step in range(settle + int(seconds / dt)):
        if step < settle:
            specific = G + 9.0 * (0.0 - z) - 6.0 * vz
        else:
            z_start = z if z_start is None else z_start
            specific = G + GAINS.k_v * (-vz)         # (4.42), v = 0
        u = hte.normalised(specific)
        hte.command(u, 1.0)
        vz += (k_true * u - G) * dt
        z += vz * dt
        vz_meas = vz + 0.01 * rng.standard_normal()   # differentiated-mocap noise
        if estimate:
            hte.update((vz_meas - vz_meas_prev) / dt, G)
        vz_meas_prev = vz_meas
    return z - z_start, vz, hte.k, k_true


def test_hover_thrust_estimate_keeps_the_k_v_channel_from_running_away():
    dz, vz, k, k_true = _vertical_flight(0.03, estimate=True)
    assert k == pytest.approx(k_true, rel=2e-3)
    # residual: the estimate's noise (mocap velocity, 1 cm/s) leaves ~0.05 % of thrust error,
    # a drift of centimetres per second (0.75 m over the 30 s with this noise draw)
    assert abs(vz) < 0.1 and abs(dz) < 1.5
    # without the estimate the 3 % thrust-map error of the lab profile drives z_dot toward
    # g delta / k_v ~ 29 m/s once (4.42) flies
    dz_open, vz_open, _, _ = _vertical_flight(0.03, estimate=False)
    assert vz_open > 5.0 and dz_open > 50.0
