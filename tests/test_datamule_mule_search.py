"""Direction estimate of the data mule, (4.43)-(4.47) (docs/datamule.md, Part B).

Closed forms of the averages and of mu, and mu against the channel's own RSS of the four
arm antennas (channel.measurement.measure_rf, Fig. 3.4 pattern, Table 4.3 RF link).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bridge.geometry import rotation_from_euler_zxy
from channel.antenna import RadioBatch
from channel.measurement import measure_rf
from channel.params import load_antenna, load_rf
from mission.datamule.placement import draw_placement
from mission.datamule.search import (
    DirectionSearch, SearchConfig, antenna_layout, direction_estimate, min_max_normalise,
)

LAYOUT = antenna_layout()


def _rotation(roll=0.0, pitch=0.0, yaw=0.0) -> np.ndarray:
    return rotation_from_euler_zxy(np.array(roll), np.array(pitch), np.array(yaw))


def test_layout_is_the_plus_frame_of_fig_3_4():
    np.testing.assert_allclose(LAYOUT, 0.17 * np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]), atol=1e-12)


def test_min_max_normalisation_4_45():
    np.testing.assert_allclose(min_max_normalise([-50.0, -55.0, -70.0, -65.0]), [1.0, 0.75, 0.0, 0.25])
    np.testing.assert_array_equal(min_max_normalise([-60.0] * 4), np.zeros(4))   # no direction at all


def test_mu_picks_the_larger_of_each_opposite_pair_4_46():
    q = [-50.0, -55.0, -70.0, -65.0]                       # Q-bar = [1, 0.75, 0, 0.25]
    np.testing.assert_allclose(direction_estimate(q, np.eye(3), LAYOUT), [0.17, 0.1275, 0.0])
    q = [-70.0, -65.0, -50.0, -55.0]                       # mirrored: antennas 3 and 4
    np.testing.assert_allclose(direction_estimate(q, np.eye(3), LAYOUT), [-0.17, -0.1275, 0.0])
    # mu is in the world frame: yawed by 90 deg, antenna 1 points along +y
    np.testing.assert_allclose(direction_estimate([-50.0, -55.0, -70.0, -65.0], _rotation(yaw=math.pi / 2), LAYOUT),
                               [-0.1275, 0.17, 0.0], atol=1e-12)


def test_mu_is_horizontal_but_for_the_tilt():
    q = [-50.0, -60.0, -70.0, -60.0]                       # only antenna 1: mu along the arm
    assert direction_estimate(q, np.eye(3), LAYOUT)[2] == 0.0
    pitch = 0.1                                            # nose down by 0.1 rad
    mu = direction_estimate(q, _rotation(pitch=pitch), LAYOUT)
    assert mu[2] == pytest.approx(-0.17 * math.sin(pitch))
    assert mu[0] == pytest.approx(0.17 * math.cos(pitch))


def test_exponential_averages_4_43_and_4_47():
    search = DirectionSearch(SearchConfig(eta=0.9), LAYOUT)
    search.add_rf([-60.0, -60.0, -60.0, -60.0])            # the first sample initialises Q
    for _ in range(10):
        search.add_rf([-50.0, -70.0, -60.0, -60.0])
    expected = np.array([-50.0, -70.0, -60.0, -60.0]) + np.array([-10.0, 10.0, 0.0, 0.0]) * 0.9**10
    np.testing.assert_allclose(search.q, expected)
    search.add_rf([-50.0, -np.inf, -60.0, -60.0])          # an incomplete sample is skipped
    np.testing.assert_allclose(search.q, expected)
    search.add_optical(-np.inf)                            # no light: the floor
    assert search.o == -100.0
    search.add_optical(-20.0)
    assert search.o == pytest.approx(0.9 * -100.0 + 0.1 * -20.0)


def test_mu_every_n_samples_and_hover_above_tau():
    search = DirectionSearch(SearchConfig(eta=0.9, samples_per_period=100, tau_ow_dbm=-25.0), LAYOUT)
    for k in range(1, 201):
        search.add_rf([-50.0, -55.0, -70.0, -65.0])
        search.add_optical(-np.inf)
        updated = search.tick(np.eye(3))
        assert updated == (k % 100 == 0)
    assert search.updates == 2
    np.testing.assert_allclose(search.desired_direction(), [0.17, 0.1275, 0.0])
    for _ in range(100):
        search.add_optical(-20.0)                          # O climbs past tau_OW = -25 dBm
    assert search.optical_above_threshold
    np.testing.assert_array_equal(search.desired_direction(), np.zeros(3))   # hover


def _channel_rss(mule: np.ndarray, sensor: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    radios = RadioBatch(np.array([mule, sensor], float), np.stack([_rotation(yaw=yaw), np.eye(3)]), ("quad4", "omni"))
    m = measure_rf(radios, load_rf("rf_table_4_3"), load_antenna(), np.random.default_rng(0))
    return m.rss_per_antenna[0, 1]                         # the mule's four antennas, from the sensor


@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_mu_points_within_45_deg_of_the_sensor_from_the_channels_rss(yaw):
    """Noise-free Table 4.3 RSS, 10 m away and 2 m up: the bearing error of (4.46) is bounded by
    the quantisation of two antennas (45 deg) at every bearing."""
    sensor = np.zeros(3)
    worst = 0.0
    for bearing in np.linspace(-math.pi, math.pi, 73):
        mule = np.array([-10.0 * math.cos(bearing), -10.0 * math.sin(bearing), 2.0])   # sensor at `bearing`
        mu = direction_estimate(_channel_rss(mule, sensor, yaw), _rotation(yaw=yaw), LAYOUT)
        error = abs(math.remainder(math.atan2(mu[1], mu[0]) - bearing, 2 * math.pi))
        worst = max(worst, error)
    assert worst <= math.radians(45.0) + 1e-9


def test_overhead_every_antenna_is_on_the_floor():
    """Right above the sensor no antenna sees it in its main lobe: the four RSS agree and mu
    carries no direction (what the mule meets once it is above the sensor, Fig. 4.16(a))."""
    rss = _channel_rss(np.array([0.0, 0.0, 10.0]), np.zeros(3))
    assert np.ptp(rss) < 1e-3
    np.testing.assert_array_equal(direction_estimate(rss, np.eye(3), LAYOUT), np.zeros(3))


def test_sweep_placement_matches_sec_4_3_4():
    for seed in range(50):
        a, b = draw_placement(seed, (0.0, 0.0, 0.0)), draw_placement(seed, (0.0, 0.0, 0.0))
        np.testing.assert_array_equal(a.start, b.start)    # the mule and the sensor draw the same
        assert np.linalg.norm(a.start - a.sensor) == pytest.approx(25.0)
        assert 5.0 <= a.start[2] <= 20.0 and a.sensor[2] == 0.0
        assert a.start[:2].tolist() == [0.0, 0.0]          # above the pad
        assert np.hypot(*(a.sensor[:2] - a.start[:2])) <= 40.0 * math.sqrt(2)
    assert len({float(draw_placement(s, (0, 0, 0)).start[2]) for s in range(10)}) == 10
