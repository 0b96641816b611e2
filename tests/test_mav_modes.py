"""PX4 custom-mode numbering (px4_custom_mode.h) and HEARTBEAT flags."""

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.px4_modes import (FlightMode, base_mode_flags, decode_custom_mode,
                                    encode_custom_mode, mode_from_px4)


@pytest.mark.parametrize("mode, main, sub, custom", [
    (FlightMode.MANUAL, 1, 0, 0x00010000),
    (FlightMode.POSCTL, 3, 0, 0x00030000),
    (FlightMode.OFFBOARD, 6, 0, 0x00060000),
    (FlightMode.AUTO_READY, 4, 1, 0x01040000),
    (FlightMode.AUTO_TAKEOFF, 4, 2, 0x02040000),
    (FlightMode.AUTO_LOITER, 4, 3, 0x03040000),
    (FlightMode.AUTO_LAND, 4, 6, 0x06040000),
])
def test_custom_mode_bits(mode, main, sub, custom):
    assert (mode.main_mode, mode.sub_mode) == (main, sub)
    assert mode.custom_mode == custom == encode_custom_mode(main, sub)
    assert decode_custom_mode(custom) == (main, sub)
    assert mode_from_px4(main, sub) is mode


def test_pymavlink_names_our_modes_like_px4():
    # mavutil's PX4 decoder is what MAVProxy shows; it must agree with our numbering
    for name, mode in [("OFFBOARD", FlightMode.OFFBOARD), ("LOITER", FlightMode.AUTO_LOITER),
                       ("POSCTL", FlightMode.POSCTL), ("LAND", FlightMode.AUTO_LAND),
                       ("TAKEOFF", FlightMode.AUTO_TAKEOFF), ("MANUAL", FlightMode.MANUAL)]:
        assert mavutil.px4_map[name][1:] == (mode.main_mode, mode.sub_mode)
    hb = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
        base_mode_flags(FlightMode.AUTO_LOITER, True), FlightMode.AUTO_LOITER.custom_mode, 4, 3)
    assert mavutil.mode_string_v10(hb) == "LOITER"
    hb.custom_mode = FlightMode.OFFBOARD.custom_mode
    assert mavutil.mode_string_v10(hb) == "OFFBOARD"


def test_base_mode_armed_flag_and_unknown_modes():
    assert base_mode_flags(FlightMode.OFFBOARD, True) & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert not base_mode_flags(FlightMode.OFFBOARD, False) & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert base_mode_flags(FlightMode.OFFBOARD, False) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert mode_from_px4(4, 0) is None and mode_from_px4(9, 0) is None and mode_from_px4(6, 1) is None
