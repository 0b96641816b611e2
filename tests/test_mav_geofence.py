"""Geofence geometry against closed forms, and the vehicle's reaction (GF_ACTION,
SYS_STATUS health, STATUSTEXT) and rally-point Return on the pure endpoint (no processes)."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.config import HomeConfig
from vehicles.mav.gcs import GroundStation
from vehicles.mav.geofence import (Circle, Fence, Polygon, braking_point, breach_reason, clearance,
                                   distance_to_polygon_edge, fence_from_items, inside_areas, inside_polygon,
                                   last_inside)
from vehicles.mav.mission_protocol import FENCE, MISSION, RALLY, MissionItem
from vehicles.mav.rtl import return_destination
from vehicles.mav.telemetry import geodetic_from_enu

SYSID = 7
HOME = HomeConfig(35.0844, -106.6504, 1619.0)
RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
POLY_IN, POLY_OUT = (mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                     mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
CIRCLE_IN, CIRCLE_OUT = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


def test_point_in_polygon_matches_closed_forms_for_a_square_a_triangle_and_an_l_shape():
    rng = np.random.default_rng(3)
    points = rng.uniform(-2.0, 2.0, size=(2000, 2))
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)  # concave
    for x, y in points:
        assert inside_polygon((x, y), SQUARE) == (max(abs(x), abs(y)) < 1.0)
        assert inside_polygon((x, y), triangle) == (x > 0 and y > 0 and x + y < 1)
        in_ell = 0 < x < 2 and 0 < y < 2 and (x < 1 or y < 1)
        assert inside_polygon((x, y), ell) == in_ell
        assert inside_polygon((x, y), ell[::-1]) == in_ell  # either winding


def test_distance_to_polygon_edge_is_the_euclidean_distance_to_the_boundary():
    assert distance_to_polygon_edge((0.0, 0.0), SQUARE) == pytest.approx(1.0)
    assert distance_to_polygon_edge((3.0, 0.5), SQUARE) == pytest.approx(2.0)
    assert distance_to_polygon_edge((2.0, 2.0), SQUARE) == pytest.approx(math.sqrt(2.0))
    fence = Fence((Polygon(SQUARE * 5.0, True),), (Circle(np.array([1.0, 0.0]), 1.0, False),))
    assert clearance(fence, np.array([-4.0, 0.0, 3.0]), 0.0, 0.0) == pytest.approx(1.0)  # west edge
    assert clearance(fence, np.array([2.5, 0.0, 3.0]), 0.0, 0.0) == pytest.approx(0.5)  # the circle
    assert clearance(fence, np.array([0.0, 3.0, 3.0]), 0.0, 3.5) == pytest.approx(0.5)  # max altitude


def test_inclusion_and_exclusion_areas_combine_as_px4_does():
    keep_out = Circle(np.zeros(2), 0.5, inclusion=False)
    fence = Fence((Polygon(SQUARE, True),), (keep_out,))
    assert inside_areas(fence, np.array([0.8, 0.0]))
    assert not inside_areas(fence, np.array([0.2, 0.0]))  # inside the exclusion circle
    assert not inside_areas(fence, np.array([1.5, 0.0]))  # outside the only inclusion
    two = Fence((Polygon(SQUARE, True), Polygon(SQUARE + [3.0, 0.0], True)))
    assert inside_areas(two, np.array([3.5, 0.0])) and not inside_areas(two, np.array([1.5, 0.0]))
    exclusion_only = Fence((Polygon(SQUARE, False),))
    assert inside_areas(exclusion_only, np.array([5.0, 5.0])) and not inside_areas(exclusion_only, np.zeros(2))
    assert breach_reason(Fence(), np.array([3.0, 4.0, 2.0]), 4.9, 0.0) == "max distance from home"
    assert breach_reason(Fence(), np.array([3.0, 4.0, 2.0]), 5.1, 1.9) == "max altitude"
    assert breach_reason(Fence(), np.array([3.0, 4.0, 2.0]), 0.0, 0.0) is None  # 0 disables


def test_braking_point_and_the_last_point_inside_along_a_path():
    # v^2 / (2 a): 4 m/s at 2 m/s^2 stops 4 m on, along v; vertical speed ignored
    np.testing.assert_allclose(braking_point(np.array([1.0, 2.0, 3.0]), np.array([0.0, -4.0, 1.0]), 2.0),
                               [1.0, -2.0, 3.0])
    fence = Fence((Polygon(SQUARE * 5.0, True),))
    edge = last_inside(fence, np.array([0.0, 0.0, 3.0]), np.array([8.0, 6.0, 3.0]), 0.0, 0.0)
    np.testing.assert_allclose(edge, [5.0, 3.75, 3.0], atol=0.01)  # leaves through x = 5
    edge = last_inside(Fence(), np.array([0.0, 0.0, 3.0]), np.array([0.0, 30.0, 3.0]), 20.0, 0.0)
    np.testing.assert_allclose(edge, [0.0, 20.0, 3.0], atol=0.01)  # GF_MAX_HOR_DIST circle


def _item(seq, command, east, north, param1, mission_type=FENCE, z=0.0):
    lat, lon, _ = geodetic_from_enu(np.array([east, north, 0.0]), HOME)
    return MissionItem(seq, RELATIVE, command, 1, param1, 0.0, 0.0, 0.0, int(round(lat * 1e7)),
                       int(round(lon * 1e7)), z, mission_type)


def test_fence_plan_items_become_enu_polygons_and_circles():
    corners = [(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)]
    items = [_item(i, POLY_IN, e, n, 4) for i, (e, n) in enumerate(corners)]
    items.append(_item(4, CIRCLE_OUT, 2.0, 1.0, 1.5))
    items += [_item(5, POLY_OUT, 0.0, 0.0, 3), _item(6, POLY_OUT, 1.0, 0.0, 3)]  # cut short: dropped
    fence = fence_from_items(items, HOME)
    assert len(fence.polygons) == 1 and fence.polygons[0].inclusion
    np.testing.assert_allclose(fence.polygons[0].vertices_m, corners, atol=0.01)  # 1e-7 deg ~ 1 cm
    (circle,) = fence.circles
    assert not circle.inclusion and circle.radius_m == 1.5
    np.testing.assert_allclose(circle.centre_m, [2.0, 1.0], atol=0.01)


def test_return_goes_to_the_closest_of_home_and_the_rally_points():
    rally = [np.array([10.0, 0.0, 5.0]), np.array([0.0, -3.0, 2.0])]
    np.testing.assert_allclose(return_destination(np.array([9.0, 1.0, 4.0]), rally), [10.0, 0.0])
    np.testing.assert_allclose(return_destination(np.array([0.5, -2.0, 4.0]), rally), [0.0, -3.0])
    np.testing.assert_allclose(return_destination(np.array([1.0, 1.0, 4.0]), rally), [0.0, 0.0])


# --- the vehicle ------------------------------------------------------------------------
def _flying(east, north, up=3.0, v_east=0.0):
    return VehicleSnapshot(np.array([east, north, up]), np.array([v_east, 0.0, 0.0]),
                           np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 9.81]), landed=False)


def _upload(ep, gcs, items, mission_type):
    msgs = [mavlink.MAVLink_mission_count_message(SYSID, 1, len(items), mission_type)]
    msgs += [mavlink.MAVLink_mission_item_int_message(
        SYSID, 1, it.seq, it.frame, it.command, 0, 1, it.param1, 0.0, 0.0, math.nan, it.x, it.y, it.z,
        mission_type) for it in items]
    acks = []
    for msg in msgs:
        ep.receive(gcs.frame(msg), 0, "udp")
        acks += [m for m in gcs.parse(ep.drain()) if m.get_type() == "MISSION_ACK"]
    assert [a.type for a in acks] == [mavlink.MAV_MISSION_ACCEPTED]


def _armed_in_offboard(gf_action):
    ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {"params": {"GF_ACTION": gf_action}}))
    gcs = GroundStation()
    corners = [(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)]
    _upload(ep, gcs, [_item(i, POLY_IN, e, n, 4) for i, (e, n) in enumerate(corners)], FENCE)
    ep.update(0, _flying(0.0, 0.0))
    setpoint = mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b110111111000, 0.0, 8.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0)
    for msg in (setpoint, gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1),
                gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, 1, 6)):
        ep.receive(msg if isinstance(msg, bytes) else gcs.frame(msg), 0, "udp")
    assert ep.commander.mode is FlightMode.OFFBOARD
    gcs.parse(ep.drain())
    return ep, gcs, setpoint


def _step(ep, gcs, setpoint, t_us, snapshot):
    ep.receive(gcs.frame(setpoint), t_us, "udp")
    ep.update(t_us, snapshot)
    return gcs.parse(ep.drain())


@pytest.mark.parametrize("gf_action, mode, armed", [
    (1, FlightMode.OFFBOARD, True), (2, FlightMode.AUTO_LOITER, True), (3, FlightMode.AUTO_RTL, True),
    (4, FlightMode.OFFBOARD, False), (5, FlightMode.AUTO_LAND, True)])
def test_crossing_the_fence_warns_clears_the_health_bit_and_takes_gf_action(gf_action, mode, armed):
    ep, gcs, setpoint = _armed_in_offboard(gf_action)
    inside = _step(ep, gcs, setpoint, 1_000_000, _flying(4.9, 0.0))
    status = [m for m in inside if m.get_type() == "SYS_STATUS"][-1]
    assert status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE
    outside = _step(ep, gcs, setpoint, 2_000_000, _flying(5.1, 0.0))
    texts = [m.text for m in outside if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Geofence violation: fence area") for t in texts), texts
    status = [m for m in outside if m.get_type() == "SYS_STATUS"][-1]
    assert not status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE
    assert (ep.commander.mode, ep.commander.armed) == (mode, armed)
    if gf_action == 2:  # Hold where it broke the fence
        np.testing.assert_allclose(ep.navigator.hold_target().position_m, [5.1, 0.0, 3.0])
    again = _step(ep, gcs, setpoint, 2_010_000, _flying(5.2, 0.0))
    assert not [m for m in again if m.get_type() == "STATUSTEXT"]  # once per breach
    back = _step(ep, gcs, setpoint, 3_000_000, _flying(4.0, 0.0))
    status = [m for m in back if m.get_type() == "SYS_STATUS"][-1]
    assert status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE


def test_a_predicted_breach_holds_short_of_the_boundary():
    ep, gcs, setpoint = _armed_in_offboard(2)
    # 4 m/s east: brakes in 16 / (2 * MPC_ACC_HOR 3) = 2.67 m
    assert not [m for m in _step(ep, gcs, setpoint, 1_000_000, _flying(2.3, 0.0, v_east=4.0))
                if m.get_type() == "STATUSTEXT"]
    assert ep.commander.mode is FlightMode.OFFBOARD and not ep.geofence.breached
    texts = [m.text for m in _step(ep, gcs, setpoint, 1_010_000, _flying(2.4, 0.0, v_east=4.0))
             if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Geofence violation: fence area, Hold") for t in texts), texts
    assert ep.commander.mode is FlightMode.AUTO_LOITER
    np.testing.assert_allclose(ep.navigator.hold_target().position_m, [4.0, 0.0, 3.0], atol=0.01)  # 5 m edge - HOLD_MARGIN_M


def test_clearing_the_fence_clears_the_breach_and_a_new_fence_acts_again():
    ep, gcs, setpoint = _armed_in_offboard(1)  # warn only: the vehicle stays in OFFBOARD
    texts = [m.text for m in _step(ep, gcs, setpoint, 1_000_000, _flying(6.0, 0.0)) if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Geofence violation") for t in texts) and ep.geofence.breached
    fence_plan = list(ep.navigator.plans[FENCE])
    ep.geofence.set_plan([])  # no area and no distance limit: nothing left to break
    status = [m for m in _step(ep, gcs, setpoint, 2_000_000, _flying(60.0, 0.0)) if m.get_type() == "SYS_STATUS"]
    assert not ep.geofence.breached and ep.geofence.reason is None
    assert status[-1].onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE
    ep.geofence.set_plan(fence_plan)  # the same fence again: outside it, the vehicle warns again
    texts = [m.text for m in _step(ep, gcs, setpoint, 3_000_000, _flying(6.0, 0.0)) if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Geofence violation: fence area") for t in texts), texts


def test_max_distance_and_altitude_parameters_breach_without_a_fence_plan():
    ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {"params": {
        "GF_MAX_HOR_DIST": 20.0, "GF_MAX_VER_DIST": 10.0, "GF_ACTION": 1, "GF_PREDICT": 0}}))
    ep.commander.armed = True
    for snapshot, reason in ((_flying(12.0, 16.1), "max distance from home"),
                             (_flying(0.0, 0.0, 10.5), "max altitude"), (_flying(12.0, 15.9, 9.0), None)):
        ep.update(0, snapshot)
        assert ep.geofence.reason == reason


def test_return_lands_at_the_closest_rally_point():
    ep, gcs = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {})), GroundStation()
    _upload(ep, gcs, [_item(0, mavlink.MAV_CMD_NAV_RALLY_POINT, 20.0, 0.0, 0.0, RALLY, 3.0)], RALLY)
    ep.update(0, _flying(15.0, 0.0, 70.0))
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "udp")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH), 0, "udp")
    assert ep.commander.mode is FlightMode.AUTO_RTL
    ep.update(10_000, _flying(15.0, 0.0, 70.0))  # above RTL_RETURN_ALT: straight to the point
    for k in range(2, 1000):  # the leg's reference point runs to the rally point and stops there
        target = ep.navigator.target(k * 10_000, _flying(15.0, 0.0, 70.0))
    np.testing.assert_allclose(target.position_m[:2], [20.0, 0.0], atol=0.01)


def _on_the_ground(east, north):
    return VehicleSnapshot(np.array([east, north, 0.0]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]),
                           np.zeros(3), np.array([0.0, 0.0, 9.81]), landed=True)


@pytest.mark.parametrize("gf_action, east, armed", [(2, 6.0, False), (2, 0.0, True), (0, 6.0, True)])
def test_arming_outside_the_fence_is_denied_as_px4_does(gf_action, east, armed):
    ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {"params": {"GF_ACTION": gf_action}}))
    gcs = GroundStation()
    corners = [(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)]
    _upload(ep, gcs, [_item(i, POLY_IN, e, n, 4) for i, (e, n) in enumerate(corners)], FENCE)
    ep.update(0, _on_the_ground(east, 0.0))
    gcs.parse(ep.drain())
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 10_000, "udp")
    ep.update(10_000, _on_the_ground(east, 0.0))
    msgs = gcs.parse(ep.drain())
    (ack,) = [m for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert ep.commander.armed is armed
    assert ack.result == (mavlink.MAV_RESULT_ACCEPTED if armed else mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
    text = "".join(m.text for m in msgs if m.get_type() == "STATUSTEXT")
    assert ("Arming denied: vehicle outside geofence" in text) is not armed, text
    if not armed:  # a forced arm (param2 = 21196) skips the checks, as in PX4
        ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196), 20_000, "udp")
        assert ep.commander.armed


@pytest.mark.parametrize("second_east, started", [(4.0, True), (8.0, False)])
def test_a_mission_with_a_waypoint_outside_the_fence_does_not_start(second_east, started):
    ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {}))
    gcs = GroundStation()
    corners = [(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)]
    _upload(ep, gcs, [_item(i, POLY_IN, e, n, 4) for i, (e, n) in enumerate(corners)], FENCE)
    waypoints = [(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0), (1, mavlink.MAV_CMD_NAV_WAYPOINT, 2.0),
                 (2, mavlink.MAV_CMD_NAV_WAYPOINT, second_east)]
    _upload(ep, gcs, [_item(seq, cmd, east, 0.0, 0.0, MISSION, z=3.0) for seq, cmd, east in waypoints], MISSION)
    ep.update(0, _on_the_ground(0.0, 0.0))
    gcs.parse(ep.drain())
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_MISSION_START, 0, 0), 10_000, "udp")
    msgs = gcs.parse(ep.drain())
    (ack,) = [m for m in msgs if m.get_type() == "COMMAND_ACK"]
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert (ep.commander.mode is FlightMode.AUTO_MISSION) is started
    assert ack.result == (mavlink.MAV_RESULT_ACCEPTED if started else mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
    assert ("Geofence violation for waypoint 3" in texts) is not started, texts
