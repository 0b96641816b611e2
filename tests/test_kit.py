"""The flight kit's pieces on their own: keys, moves, holds, the offboard handshake."""

from __future__ import annotations

import numpy as np
import pytest

from bridge.schemas.keys import mav_in, mav_out
from mission.kit.flight import FlightConfig, OffboardFlight, Phase
from mission.kit.holds import AltitudeGains, AltitudeHold
from mission.kit.inversion import InversionLimits, invert_dynamics
from mission.kit.link import MISSION_SYSID, OffboardLink
from mission.kit.minimum_jerk import minimum_jerk


def test_the_link_declares_the_vehicles_keys_and_speaks_as_the_mission():
    link = OffboardLink(7)
    assert link.publishes == (mav_in(7),) and link.subscribes == {mav_out(7): None}
    assert link.mav.system_id == MISSION_SYSID == 190
    assert not link.advance() and link.take_frames()  # the arm command goes out at once


def test_minimum_jerk_per_coordinate_is_the_scalar_move_rests_at_its_ends():
    a, b = np.array([0.0, 1.0]), np.array([2.0, -1.0])
    r, dr, ddr = minimum_jerk(a, b, 4.0, 1.3)
    for k in range(2):
        assert (r[k], dr[k], ddr[k]) == minimum_jerk(float(a[k]), float(b[k]), 4.0, 1.3)
    assert minimum_jerk(0.0, 2.0, 4.0, 2.0)[0] == pytest.approx(1.0)        # symmetric: half way
    assert minimum_jerk(0.0, 2.0, 4.0, 9.0) == (2.0, 0.0, 0.0)
    assert minimum_jerk(0.0, 2.0, 4.0, -1.0) == (0.0, 0.0, 0.0)


def test_altitude_hold_integrates_only_off_the_ground_and_clamps():
    hold = AltitudeHold(AltitudeGains(k_p=1.0, k_v=0.0, k_i=1.0, integral_bound=0.5), 0.1, ground_z=0.0)
    hold(2.0, 0.0, 0.0, 0.01, 0.0)
    assert hold.integral == 0.0                     # on the pad: no windup
    for _ in range(100):
        hold(2.0, 0.0, 0.0, 0.5, 0.0)
    assert hold.integral == 0.5
    assert hold(2.0, 0.0, 0.0, 0.5, 0.0) == pytest.approx(1.5 + 0.5)


def test_inversion_limits_hold_tilt_and_vertical_force():
    roll, pitch, thrust = invert_dynamics([30.0, 0.0, -20.0], np.zeros(3), 1.0, 0.0, 9.81, InversionLimits(0.3, 0.2))
    assert pitch == pytest.approx(0.3) and roll == pytest.approx(0.0)
    assert thrust * np.cos(pitch) == pytest.approx(0.2 * 9.81)
    hover = invert_dynamics(np.zeros(3), np.zeros(3), 0.5, 1.0)
    assert hover == pytest.approx((0.0, 0.0, 0.5 * 9.81))


def test_the_flight_stays_in_preflight_until_offboard_is_accepted():
    flight = OffboardFlight(3, FlightConfig(height_m=1.0, max_total_thrust_n=20.0))
    assert flight.publishes == (mav_in(3),)
    for t_us in range(0, 100_000, 10_000):      # no vehicle answers: arm is never acknowledged
        frames = flight.step(t_us, b"", None)
        assert frames                            # the idle setpoint stream (PX4 wants it first)
    assert flight.phase is Phase.PREFLIGHT and not flight.flying and not flight.landed
