"""A QGroundControl geofence enforced in flight, over real UDP, by pymavlink.

The ground station uploads a fence as QGroundControl does (MISSION_COUNT with
mission_type FENCE, each MISSION_REQUEST_INT answered with a
NAV_FENCE_POLYGON_VERTEX_INCLUSION item, frame GLOBAL, param1 = vertex count; MISSION_ACK),
takes off, then flies offboard toward a point beyond the fence's east edge (SYS_STATUS
asked at 10 Hz with SET_MESSAGE_INTERVAL). With PX4's defaults (GF_PREDICT 1, GF_ACTION 2)
the vehicle reports "Geofence violation" when its braking point would cross the edge,
clears SYS_STATUS's GEOFENCE health bit while it would, and holds short of the edge: it
never crosses it, stops within BRAKING_BOUND_M of it and stays there.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import read_summary
from test_gcs_common import (GroundStation, custom_main_mode, finish_run, free_ports, read_csv,
                             start_run, write_scenario)
from vehicles.mav.config import HomeConfig
from vehicles.mav.telemetry import geodetic_from_enu

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

HOME = HomeConfig(35.0844, -106.6504, 1619.0)  # px4_defaults.toml
EDGE_M = 6.0  # half side of the square inclusion fence about home
GOAL_EAST_M = 12.0  # offboard position setpoint, beyond the east edge
ALT_M = 3.0
# the breach is predicted at MPC_XY_CRUISE (5 m/s) with MPC_ACC_HOR (3 m/s^2): 4.2 m short
# of the edge; the hold point is 1 m short of it (HOLD_MARGIN_M), overshot by ~0.5 m
BRAKING_BOUND_M = 1.5
PX4_HOLD = (4, 3)  # AUTO / LOITER


def _fence_items() -> list:
    corners = [(-EDGE_M, -EDGE_M), (EDGE_M, -EDGE_M), (EDGE_M, EDGE_M), (-EDGE_M, EDGE_M)]
    items = []
    for seq, (east, north) in enumerate(corners):
        lat, lon, _ = geodetic_from_enu(np.array([east, north, 0.0]), HOME)
        items.append(mavlink.MAVLink_mission_item_int_message(
            1, 1, seq, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0, 1,
            len(corners), 0.0, 0.0, 0.0, int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0,
            mavlink.MAV_MISSION_TYPE_FENCE))
    return items


def _upload_fence(gcs: GroundStation, items: list) -> int:
    """QGC's upload of a FENCE plan; the MISSION_ACK type."""
    fence = mavlink.MAV_MISSION_TYPE_FENCE
    gcs.last.pop("MISSION_ACK", None)
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), fence))
    end = time.monotonic() + 10.0
    while time.monotonic() < end:
        gcs.poll(0.02)
        request = gcs.last.pop("MISSION_REQUEST_INT", None)
        if request is not None and request.mission_type == fence:
            gcs.send(items[request.seq])
        ack = gcs.last.pop("MISSION_ACK", None)
        if ack is not None and ack.mission_type == fence:
            return int(ack.type)
    raise AssertionError("fence upload did not finish")


def _position_setpoint(east: float, north: float, up: float):
    return mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b100111111000, north, east, -up, 0, 0, 0, 0, 0, 0, 0.0, 0)


def test_qgc_fence_breach_in_offboard_holds_short_of_the_edge(tmp_path):
    ports = free_ports()
    scenario = write_scenario(tmp_path / "fence.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [0.0, 0.0, 0.0], "yaw_deg": 90.0}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=40.0, rtf=2.0)
    out = tmp_path / "run"
    health = []  # SYS_STATUS GEOFENCE health while flying toward the edge
    with GroundStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            assert _upload_fence(gcs, _fence_items()) == mavlink.MAV_MISSION_ACCEPTED
            assert gcs.command(1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                               mavlink.MAVLINK_MSG_ID_SYS_STATUS, 100_000) == 0
            assert gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == 0
            end = time.monotonic() + 5.0
            while time.monotonic() < end:  # offboard needs setpoints before the switch
                gcs.send(_position_setpoint(0.0, 0.0, ALT_M))
                gcs.poll(0.05)
            assert gcs.command(1, mavlink.MAV_CMD_DO_SET_MODE, 1.0, 6.0) == 0
            end = time.monotonic() + 8.0
            while time.monotonic() < end:  # climb inside the fence
                gcs.send(_position_setpoint(0.0, 0.0, ALT_M))
                gcs.poll(0.05)
            gcs.statustexts.clear()
            end = time.monotonic() + 15.0
            held = False
            while time.monotonic() < end and not held:
                gcs.send(_position_setpoint(GOAL_EAST_M, 0.0, ALT_M))
                gcs.poll(0.05)
                status = gcs.last.pop("SYS_STATUS", None)
                if status is not None:
                    health.append(bool(status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE))
                hb = gcs.last.get("HEARTBEAT")
                held = hb is not None and (custom_main_mode(hb), hb.custom_mode >> 24) == PX4_HOLD
            assert held, f"no Hold after the breach; texts {gcs.statustexts}"
            gcs.poll(4.0)  # the user stops sending; the vehicle stays held
            texts = list(gcs.statustexts)
        finally:
            rc = finish_run(proc, timeout_s=60.0)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert any(t.startswith("Geofence violation: fence area, Hold") for t in texts), texts
    assert health[0] and not all(health), health  # healthy inside, then the breach shows
    rows = read_csv(out / "quad1.csv")
    east = np.array([rows[t]["x_m"] for t in sorted(rows)])
    short, final = float(EDGE_M - east.max()), float(EDGE_M - east[-1])
    print(f"fence reaction: closest {short:.3f} m short of the edge, held {final:.3f} m short")
    assert 0.0 < short < BRAKING_BOUND_M and 0.0 < final < BRAKING_BOUND_M
    assert east.max() < GOAL_EAST_M - 3.0  # it did not go on to the setpoint
    vehicle = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]
    assert vehicle["mavlink"]["internal_errors"] == 0
