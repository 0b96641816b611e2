"""Optical link (4.1)-(4.10), (4.37), pointing geometry and the connectivity cone."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from channel.cone import (closest_point, cone_coordinates, connectivity_cone, distance_to_cone,
                          in_cone, reference_point)
from channel.optical import (ambient_power, ber_ook, bit_rate, lambert_order, link_range,
                             packet_error_rate, q_inverse, received_power, snr)
from channel.params import load_optical
from channel.pointing import fixed_axis, gimbal_axis, link_angles, optical_links, pan_tilt_towards

P41 = load_optical("optical_table_4_1")
P43 = load_optical("optical_table_4_3")


@pytest.mark.parametrize("phi_deg, d_ref, h_ref", [(0, 4.05, 2.87), (25, 3.67, 2.59), (50, 2.61, 1.84)])
def test_range_and_cone_height_section_4_1_1(phi_deg, d_ref, h_ref):
    cone = connectivity_cone(P41, 10e6, np.deg2rad(phi_deg), 1e-4)
    assert cone.slant_height_m == pytest.approx(d_ref, rel=0.01)
    assert cone.height_m == pytest.approx(h_ref, rel=0.01)
    assert cone.radius_m == pytest.approx(cone.height_m)  # Psi_c = 45 deg


def test_snr_for_ber_1e4_is_11_4_db():
    assert 10 * np.log10(q_inverse(1e-4) ** 2) == pytest.approx(11.4, abs=0.05)
    assert float(ber_ook(q_inverse(1e-4) ** 2)) == pytest.approx(1e-4, rel=1e-9)


def test_lambert_order_of_45_deg_is_2():
    assert float(lambert_order(np.deg2rad(45.0))) == pytest.approx(2.0)


def test_ambient_power_table_4_1():
    # 5.8 uW/(nm cm^2) * 100 nm * 0.8 * 1 cm^2 * 1.5^2 = 1.044 mW
    assert ambient_power(P41) == pytest.approx(1.044e-3, rel=1e-9)


def test_bit_rate_and_range_are_inverse():
    d = link_range(10e6, 0.3, P41, psi_rad=0.2)
    p = received_power(d, 0.3, 0.2, P41)
    assert float(bit_rate(p, P41)) == pytest.approx(10e6, rel=1e-9)
    assert float(ber_ook(snr(p, 10e6, P41))) == pytest.approx(1e-4, rel=1e-6)


def test_range_scales_as_bitrate_to_minus_quarter():
    ratio = link_range(1e5, 0.4, P41) / link_range(1e7, 0.4, P41)
    assert float(ratio) == pytest.approx(100 ** 0.25)


def test_packet_error_rate():
    assert float(packet_error_rate(1e-4, 125)) == pytest.approx(1 - (1 - 1e-4) ** 1000, rel=1e-9)
    assert float(packet_error_rate(0.0, 1500)) == 0.0


def test_fixed_down_and_up_transceivers_have_phi_equal_psi():
    eye = np.eye(3)
    d, phi, psi = link_angles(np.array([1.0, 2.0, 3.0]), fixed_axis(eye, "down"), np.zeros(3), fixed_axis(eye, "up"))
    assert float(phi) == pytest.approx(float(psi))  # Section 4.3.1
    assert float(d) == pytest.approx(np.sqrt(14.0))


def test_gimbal_pointed_by_4_28_has_zero_pointing_error():
    p_tx, p_rx = np.array([1.0, -2.0, 2.5]), np.array([0.3, 0.4, 0.0])
    pan, tilt = pan_tilt_towards(p_tx, p_rx)
    _, phi, _ = link_angles(p_tx, gimbal_axis(pan, tilt), p_rx, np.array([0, 0, 1.0]))
    assert float(phi) == pytest.approx(0.0, abs=1e-7)


def test_optical_links_matrix_matches_scalar_model_and_uplink():
    pos = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 2.0]])
    axes = np.array([[0, 0, 1.0], [0, 0, -1.0]])
    links = optical_links(pos, axes, P43)
    d, phi, psi = link_angles(pos[1], axes[1], pos[0], axes[0])
    assert links.power_w[1, 0] == pytest.approx(float(received_power(d, phi, psi, P43)))
    assert links.power_w[0, 1] == pytest.approx(links.power_w[1, 0])  # phi = psi both ways
    assert links.power_w[0, 0] == 0.0 and np.isneginf(links.strength_db[0, 0])
    off = optical_links(pos, axes, P43, active=np.array([True, False]))
    assert off.power_w[1, 0] == 0.0 and off.power_w[0, 1] > 0.0


angle = st.floats(0.0, np.pi, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.1, 50.0), st.floats(0.1, 50.0), angle, angle)
def test_rate_decreases_with_distance_and_pointing_error(d1, d2, phi1, phi2):
    psi = 0.1
    lo_d, hi_d = sorted((d1, d2))
    lo_p, hi_p = sorted((phi1, phi2))
    assert bit_rate(received_power(hi_d, lo_p, psi, P41), P41) <= bit_rate(received_power(lo_d, lo_p, psi, P41), P41)
    assert bit_rate(received_power(lo_d, hi_p, psi, P41), P41) <= bit_rate(received_power(lo_d, lo_p, psi, P41), P41)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.1, 50.0), angle, angle)
def test_no_optical_power_outside_the_fov(d, phi, psi):
    fov = np.deg2rad(P41.fov_half_angle_deg)
    power = float(received_power(d, phi, psi, P41))
    if psi > fov:
        assert power == 0.0
    if phi >= np.pi / 2:
        assert power == 0.0


CONE = connectivity_cone(P41, 10e6, np.deg2rad(25.0))


def test_in_cone_algorithm_4_3():
    h, r = np.array([1.0, 1.0, 3.0, -0.1]), np.array([0.9, 1.1, 0.0, 0.0])
    np.testing.assert_array_equal(in_cone(CONE, h, r), [True, False, False, False])


def test_closest_point_above_base_drops_straight_down_4_29():
    p = closest_point(CONE, np.array([0.5, 0.2, 6.0]), np.zeros(3))
    np.testing.assert_allclose(p, [0.5, 0.2, CONE.height_m])


def _cone_surface(n=400):
    t, s = np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False), np.linspace(0, 1, n))
    slant = np.stack([s * CONE.radius_m * np.cos(t), s * CONE.radius_m * np.sin(t), s * CONE.height_m], -1)
    top = np.stack([s * CONE.radius_m * np.cos(t), s * CONE.radius_m * np.sin(t), np.full_like(s, CONE.height_m)], -1)
    return np.concatenate([slant.reshape(-1, 3), top.reshape(-1, 3)])


SURFACE = _cone_surface()


@settings(max_examples=60, deadline=None)
@given(st.tuples(*[st.floats(-8, 8, allow_nan=False)] * 3), st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 2))
def test_closest_point_is_exact(p, rx_xy):
    p_rx = np.array([rx_xy[0], rx_xy[1], 0.0])
    p_tx = np.array(p)
    q = closest_point(CONE, p_tx, p_rx)
    h, r = cone_coordinates(q, p_rx)
    assert h <= CONE.height_m + 1e-9 and r <= h * CONE.radius_m / CONE.height_m + 1e-9  # q in C
    dist = float(distance_to_cone(CONE, p_tx, p_rx))
    h0, r0 = cone_coordinates(p_tx, p_rx)
    if in_cone(CONE, h0, r0):
        assert dist == 0.0
    else:
        brute = np.min(np.linalg.norm(SURFACE + p_rx - p_tx, axis=1))
        assert dist <= brute + 1e-9  # no sampled boundary point is closer
        assert dist >= brute - 0.05  # and the sampling (~2 cm) gets within reach of it


def test_reference_point_4_34():
    inside = np.array([0.5, 0.0, 2.0])
    np.testing.assert_allclose(reference_point(CONE, inside, np.zeros(3)), [0.0, 0.0, 2.0])
    outside = np.array([6.0, 0.0, 1.0])
    np.testing.assert_allclose(reference_point(CONE, outside, np.zeros(3)), closest_point(CONE, outside, np.zeros(3)))
