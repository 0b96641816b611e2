"""Body-rate offboard setpoints (PX4's rate mode): decoding, commander, client, FCU rate loop."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.geometry import rotation_from_euler_zxy
from vehicles.attitude_control import AttitudeCommand, attitude_moment, prepare_setpoint
from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.client import VehicleClient
from bridge.geometry import euler_zxy_from_quaternion, quaternion_ned_frd_to_enu_flu
from vehicles.mav.commands import decode_set_attitude_target, target_attitudes
from vehicles.mav.types import ARRAY_ROWS
from vehicles.params import load_quadrotor_params

P = load_quadrotor_params()
ATT_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE


def _msg(mask, p=0.1, q=0.2, r=0.3, thrust=0.5):
    return mavlink.MAVLink_set_attitude_target_message(0, 3, 1, mask, [1.0, 0.0, 0.0, 0.0], p, q, r, thrust)


def test_rate_setpoint_decodes_frd_rates_to_flu_and_needs_all_three():
    sp = decode_set_attitude_target(_msg(ATT_IGNORE), 0.8, 3.5)
    assert sp.body_rates
    assert (sp.roll_rate_radps, sp.pitch_rate_radps, sp.yaw_rate_radps) == pytest.approx((0.1, -0.2, -0.3))
    assert sp.thrust_normalized == pytest.approx(0.5) and sp.roll_rad is None
    missing = ATT_IGNORE | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    assert "needs roll, pitch and yaw" in decode_set_attitude_target(_msg(missing), 0.8, 3.5)
    assert "out of range" in decode_set_attitude_target(_msg(ATT_IGNORE, p=5.0), 0.8, 3.5)
    assert "not finite" in decode_set_attitude_target(_msg(ATT_IGNORE, q=math.nan), 0.8, 3.5)
    # with an attitude the body roll/pitch rates stay ignored (the attitude mode)
    att = decode_set_attitude_target(_msg(0), 0.8, 3.5)
    assert not att.body_rates and att.roll_rad == pytest.approx(0.0)


def test_client_rate_setpoint_reaches_the_commander_as_flu_rates_then_attitude_takes_over():
    quad = VehicleEndpoint(load_endpoint_config(3, "quadrotor"))
    client = VehicleClient(3)
    client.rate_setpoint(0, 0.4, -0.3, 0.2, thrust=0.6)
    client.arm()
    client.set_mode(FlightMode.OFFBOARD)
    quad.update(0, VehicleSnapshot.at_rest())
    quad.receive(client.take_frames(), 0, "bus")
    cmd = quad.active_command(0)
    assert cmd.mode is FlightMode.OFFBOARD and quad.counters.rejected_setpoints == 0
    assert cmd.body_rate_radps == pytest.approx((0.4, -0.3, 0.2))
    assert (cmd.yaw_rate_radps, cmd.thrust_normalized) == pytest.approx((0.2, 0.6))
    client.attitude_setpoint(10_000, 0.1, 0.0, yaw_rate=0.0, thrust=0.5)
    quad.receive(client.take_frames(), 10_000, "bus")
    cmd = quad.active_command(10_000)
    assert cmd.body_rate_radps is None and cmd.roll_rad == pytest.approx(0.1)
    # out-of-range rates are refused with a STATUSTEXT and keep the active setpoint
    client.rate_setpoint(20_000, 10.0, 0.0, 0.0, thrust=0.5)
    quad.receive(client.take_frames(), 20_000, "bus")
    assert quad.counters.rejected_setpoints == 1
    assert quad.active_command(20_000).roll_rad == pytest.approx(0.1)


def _rate_command(n, rates, thrust=6.0):
    rates = np.asarray(rates, dtype=float)
    return AttitudeCommand(np.zeros(n), np.zeros(n), np.zeros(n), np.full(n, thrust), body_rate_rad_s=rates)


def test_fcu_rate_loop_is_gyro_minus_k_omega_rate_error_and_mixes_with_attitude_rows():
    rng = np.random.default_rng(3)
    n = 4
    r = rotation_from_euler_zxy(rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n))
    omega = rng.uniform(-1, 1, (n, 3))
    gyro = np.cross(omega, omega @ P.inertia_kg_m2.T)
    rates = rng.uniform(-1, 1, (n, 3))
    rates[1] = np.nan                     # row 1 flies the attitude mode
    sp = prepare_setpoint(P, _rate_command(n, rates))
    m = attitude_moment(sp, r, omega, gyro, np.ones((n, 1)), np.zeros((n, 1)))
    rate_rows = [0, 2, 3]
    np.testing.assert_allclose(m[rate_rows], gyro[rate_rows] - P.k_omega * (omega[rate_rows] - rates[rate_rows]),
                               atol=1e-15)
    att = attitude_moment(prepare_setpoint(P, _rate_command(n, np.full((n, 3), np.nan))), r, omega, gyro,
                          np.ones((n, 1)), np.zeros((n, 1)))
    np.testing.assert_array_equal(m[1], att[1])
    assert np.abs(m[1] - (gyro[1] - P.k_omega * (omega[1] - rates[0]))).max() > 1e-3


def test_a_batch_of_attitude_targets_decodes_each_as_it_would_alone():
    """The batch conversion (one per vehicle participant and step) gives every message the
    bits it gets alone, and refuses the same ones for the same reasons."""
    rng = np.random.default_rng(7)
    quats = [list(q) for q in rng.normal(size=(6, 4))]
    quats[0] = [float(v) for v in quats[0] / np.linalg.norm(quats[0])]
    quats += [[math.nan, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], [0.999, 0.02, -0.03, 0.01]]
    msgs = [mavlink.MAVLink_set_attitude_target_message(0, 3, 1, 0, q, 0.0, 0.0, 0.1, 0.5) for q in quats]
    assert len(msgs) >= ARRAY_ROWS  # as arrays; alone, on floats
    batch = target_attitudes(msgs)
    for msg, attitude in zip(msgs, batch, strict=True):
        alone = target_attitudes([msg])[0]
        assert repr(attitude) == repr(alone)
        assert decode_set_attitude_target(msg, 0.8, 3.5, attitude=attitude) == decode_set_attitude_target(msg, 0.8, 3.5)
    q = np.asarray(quats[-1]) / np.linalg.norm(quats[-1])
    roll, pitch, yaw = euler_zxy_from_quaternion(quaternion_ned_frd_to_enu_flu(q))
    assert batch[-1][1:] == pytest.approx((roll, pitch, yaw), abs=1e-15)
    decoded = decode_set_attitude_target(msgs[-1], 0.8, 3.5, attitude=batch[-1])
    assert (decoded.roll_rad, decoded.pitch_rad, decoded.yaw_rad) == batch[-1][1:]
    assert "not finite" in decode_set_attitude_target(msgs[-3], 0.8, 3.5, attitude=batch[-3])
    assert "norm 0 not 1" in decode_set_attitude_target(msgs[-2], 0.8, 3.5, attitude=batch[-2])
    assert target_attitudes([]) == []
